#pragma once
/// Encodes one camera's frames into a Matroska file, flushed after every frame so that a file
/// cut by kill -9, a full disk or a power-less unplug reads back up to its last complete frame.

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

#include "capture/video_codec.h"

namespace mvcap {

struct VideoWriterOptions {
  VideoCodec codec = VideoCodec::kFfv1;
  /// MJPEG quality, 1 (worst) to 100 (best); mapped to the encoder's qscale 31..1.
  int mjpeg_quality = 90;
  /// Nominal frame rate written into the stream header (frames per second; > 0).
  double fps = 25;
  /// Flush the muxer and the file after every frame (one Matroska cluster per frame). Turning it
  /// off saves a little space and a syscall per frame and loses up to a few seconds on a crash.
  bool flush_every_frame = true;
  /// Bit-exact output (FFmpeg's AVFMT_FLAG_BITEXACT and AV_CODEC_FLAG_BITEXACT): no random
  /// Matroska segment or track ids and no library version strings, so the same frames give the
  /// same bytes on every run (the generated fixtures, which a test regenerates bit-for-bit).
  bool bit_exact = false;

  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// Writes `path` (a .mkv; FFmpeg/OpenCV decode it). Not thread-safe: one encoder thread owns it.
class VideoWriter {
 public:
  /// Creates the file. `pixel_format`: "mono8" and "bayer_*8" are stored as 8-bit gray, "bgr8"
  /// as colour. Returns nullptr with one line naming the file on failure.
  static std::unique_ptr<VideoWriter> Open(const std::string& path, int width, int height,
                                           const std::string& pixel_format,
                                           const VideoWriterOptions& options, std::string* error);
  ~VideoWriter();

  /// Encodes one frame (height x width, CV_8UC1 for gray formats, CV_8UC3 BGR for bgr8; a
  /// wrong size or type throws std::invalid_argument). `timestamp_ns` sets the presentation
  /// time (relative to the first frame, ms resolution, forced strictly increasing). Returns false
  /// with a message naming the file on an encoder or I/O failure (disk full): the frames written
  /// before stay readable.
  bool Write(const cv::Mat& image, int64_t timestamp_ns, std::string* error);
  /// Writes the trailer (index, duration) and closes. Safe to call twice.
  bool Close(std::string* error);
  /// Frames written and flushed so far.
  int64_t frames() const;
  const std::string& path() const;

 private:
  VideoWriter();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Counts the complete frames (packets) of a video by demuxing without decoding; a truncated
/// last packet is not counted. Returns -1 with a message when the file cannot be opened.
int64_t CountVideoPackets(const std::string& path, std::string* error);

/// Rewrites `path` keeping only its first `frames` packets (stream copy, no re-encode), through
/// a temporary file renamed into place. Returns false with a message on failure.
bool TruncateVideo(const std::string& path, int64_t frames, std::string* error);

}  // namespace mvcap
