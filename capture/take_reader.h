#pragma once
/// Reads the frames of a take, one frameset (all cameras at one frame index) at a time.

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "capture/take.h"

namespace mvcap {

/// Sequential reader over the videos of a take (FFmpeg through OpenCV's videoio).
class TakeReader {
 public:
  /// Opens every camera's video. Returns nullptr with a message naming the camera on failure.
  static std::unique_ptr<TakeReader> Open(const Take& take, std::string* error);
  ~TakeReader();

  const Take& take() const { return take_; }
  /// Index of the next frameset Read() returns.
  int64_t next_frame() const { return next_frame_; }
  /// Decodes the next frame of every camera into `images` (BGR 8-bit, one per camera, in take
  /// order). Returns false at the end of the take or on a decode failure; then `error` names the
  /// camera and frame ("" at a clean end).
  bool Read(std::vector<cv::Mat>* images, std::string* error);
  /// Moves to a frame index (re-opens and skips when the container cannot seek exactly).
  bool Seek(int64_t frame, std::string* error);

 private:
  TakeReader() = default;
  struct Impl;
  Take take_;
  int64_t next_frame_ = 0;
  std::unique_ptr<Impl> impl_;
};

/// Reads a camera's clean plate (BGR). Returns an empty Mat when the take has none.
cv::Mat ReadBackground(const Take& take, int camera);

}  // namespace mvcap
