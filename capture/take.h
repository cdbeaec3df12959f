#pragma once
/// The take folder: take.json, one video per camera, timestamps, clean plates
/// (docs/conventions.md, "Take folder").

#include <cstdint>
#include <string>
#include <vector>

namespace mvcap {

struct TakeCamera {
  std::string name;
  int width = 0;   ///< pixels
  int height = 0;  ///< pixels
  double fps = 0;  ///< nominal frames per second
  std::string pixel_format = "bgr8";
  std::string video;       ///< file name relative to the take folder
  int64_t frames = 0;      ///< frames written
  int64_t dropped = 0;     ///< frames counted as dropped while recording
  bool stopped = false;    ///< the camera stopped (unplugged, died) before the take ended
  std::string background;  ///< clean plate relative to the take folder, "" if none
  std::vector<int64_t> timestamps_ns;  ///< one per frame
};

struct Take {
  std::string dir;
  std::string source = "unknown";
  std::string created;              ///< ISO 8601 UTC
  std::string clock = "synthetic";  ///< "device", "host-monotonic", "synthetic", "frame-index"
  int64_t frame_count = 0;
  std::vector<TakeCamera> cameras;
  /// Where the timestamps came from when not from timestamps/*.csv: the header of an imported
  /// caliscope timestamps.csv ("caliscope sync_index,cam_id,frame_index,frame_time" or
  /// "caliscope sync_index,cam_id,frame_time"); "" otherwise.
  std::string timestamps_layout;

  /// Index of the camera with this name, or -1.
  int Find(const std::string& name) const;
  /// Absolute path of a camera's video.
  std::string VideoPath(int camera) const;
  /// Absolute path of a camera's clean plate, "" if none.
  std::string BackgroundPath(int camera) const;
};

struct ReadTakeOptions {
  /// Decode every video to check its frame count against take.json (catches truncated files).
  /// Costs a full decode; off for quick listing.
  bool verify_frames = true;
};

/// Reads a take folder: take.json + timestamps/*.csv, or a folder that holds only one video per
/// camera (names from file stems, frame index as time). Checks that every video exists and opens,
/// has the stated size, and (verify_frames) the stated number of frames; that timestamps have one
/// row per frame. Returns false with one line naming the file and camera on any failure.
bool ReadTake(const std::string& dir, const ReadTakeOptions& options, Take* take,
              std::string* error);

/// Parses take.json alone (no video, timestamp or consistency checks: those are ReadTake's),
/// for tools that must read a take that does not yet pass them, such as RepairTake. Fills the
/// take's metadata and cameras (timestamps left empty); frame_count is -1 when the file has none,
/// and a camera without `frames` gets frame_count. Returns false with a one-line message naming
/// the file when it is missing or malformed.
bool ReadTakeJson(const std::string& json_path, Take* take, std::string* error);

/// Writes take.json (through a temporary file renamed into place) and timestamps/<camera>.csv
/// for every camera. The videos are the caller's. Returns false with a message on I/O failure.
bool WriteTakeMetadata(const Take& take, std::string* error);

/// Current time as ISO 8601 UTC ("2026-12-13T21:00:00Z").
std::string NowIso8601Utc();

}  // namespace mvcap
