#pragma once
/// Writes a take folder while capturing: one encoder thread per camera behind a bounded queue,
/// videos flushed after every frame, timestamps appended after every frame, take.json rewritten
/// atomically (WriteTakeMetadata) every metadata_interval_ms with per camera `frames` written and
/// `dropped` counted. Nothing is dropped silently: a frame refused by a full queue, counted
/// by the source (CountDropped) or lost to a failed writer is counted in that camera's `dropped`.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.h"
#include "capture/video_codec.h"

namespace mvcap {

/// What happens when a camera's queue is full (the encoder is behind).
enum class QueueFullPolicy {
  kDropNewest,  ///< Push() refuses the new frame at once and counts it dropped (capture never
                ///< waits)
  kBlock,       ///< Push() waits up to block_timeout_ms for room, then drops and counts
};

struct RecorderCamera {
  std::string name;                    ///< camera name; the video is <name>.mkv
  int width = 0;                       ///< pixels
  int height = 0;                      ///< pixels
  double fps = 25;                     ///< nominal frames per second (stream header, take.json)
  std::string pixel_format = "mono8";  ///< "mono8", "bgr8", "bayer_rg8", ...
};

struct RecorderOptions {
  VideoCodec codec = VideoCodec::kFfv1;
  int mjpeg_quality = 90;  ///< 1..100 (kMjpeg only)
  /// Frames waiting per camera before the full-queue policy applies (at 25 fps, 50 = 2 s).
  int queue_capacity = 50;
  QueueFullPolicy policy = QueueFullPolicy::kDropNewest;
  int block_timeout_ms = 200;  ///< kBlock: longest wait in Push(), ms
  /// take.json (and timestamps/*.csv, rewritten by WriteTakeMetadata) refresh period, ms.
  int metadata_interval_ms = 1000;
  std::string source = "aravis";  ///< take.json "source"
  std::string clock = "device";   ///< take.json "clock"
  bool overwrite = false;         ///< allow a folder that already holds a take.json

  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// Per-camera counters (all frames are counted exactly once: queued frames end up written or
/// in dropped_writer).
struct RecorderCameraStats {
  int64_t written = 0;         ///< frames encoded and flushed to the video (and timestamped)
  int64_t dropped_source = 0;  ///< counted by the source (CountDropped)
  int64_t dropped_queue = 0;   ///< refused by a full queue
  int64_t dropped_writer = 0;  ///< lost because the writer failed (disk full, I/O error)
  int queue_depth = 0;         ///< frames waiting now
  int max_queue_depth = 0;     ///< largest queue depth seen
  bool stopped = false;        ///< MarkStopped() was called (camera gone)
  std::string error;           ///< writer failure, "" when fine
  int64_t dropped() const { return dropped_source + dropped_queue + dropped_writer; }
};

class Recorder {
 public:
  /// Creates `dir` (and timestamps/), one video per camera, writes an initial take.json and
  /// starts the encoder and metadata threads. Returns nullptr with one line naming the folder
  /// or camera on failure (folder holds a take and !overwrite, unwritable, encoder missing).
  /// Throws std::invalid_argument on bad options or an empty / duplicated camera list.
  static std::unique_ptr<Recorder> Open(const std::string& dir,
                                        const std::vector<RecorderCamera>& cameras,
                                        const RecorderOptions& options, std::string* error);
  /// Closes (see Close()) if not yet closed.
  ~Recorder();

  /// Queues `frame` of `camera` (0-based index into the Open() list; out of range throws).
  /// The image must match the camera's size and format. Returns false when the frame was not
  /// queued (full queue under the policy, writer failed, recorder closed); it is then counted in
  /// dropped_queue / dropped_writer. Thread-safe; one producer per camera keeps order.
  bool Push(int camera, const Frame& frame);
  /// Adds `n` >= 0 frames the source lost before they reached the recorder.
  void CountDropped(int camera, int64_t n);
  /// Marks a camera as stopped during the take (unplugged, dead): take.json says so.
  void MarkStopped(int camera);
  /// Snapshot of every camera's counters, in Open() order.
  std::vector<RecorderCameraStats> stats() const;
  /// Drains the queues, closes the videos and writes the final take.json / timestamps. A camera
  /// that wrote no frame at all is left out of the final take.json (logged as an error).
  /// Returns false with a message if any camera's writer failed (the take is still consistent:
  /// the frames written are readable and listed). Safe to call twice.
  bool Close(std::string* error);
  const std::string& dir() const;

 private:
  Recorder();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
