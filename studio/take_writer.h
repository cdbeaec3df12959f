#pragma once
/// Writes rendered framesets as a take folder (docs/conventions.md), deterministically.

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"

namespace mvcap {

struct SyntheticTakeOptions {
  double fps = 25.0;
  void Check() const;
};

/// Writes cam<NN>.avi (MJPEG through FFmpeg's encoder at OpenCV's default quality, about
/// 41 dB PSNR; single-threaded and deterministic, so the bytes depend only on the frames and the
/// FFmpeg version, which the AVI header names), timestamps/<cam>.csv (frame * 1e9 / fps ns), background/<cam>.png
/// and take.json into `dir` (which must exist). Frames are written as they are added.
class SyntheticTakeWriter {
 public:
  /// Opens one video per rig camera. Returns nullptr with a message naming the file on failure.
  static std::unique_ptr<SyntheticTakeWriter> Open(const std::string& dir, const Rig& rig,
                                                   const SyntheticTakeOptions& options,
                                                   std::string* error);
  ~SyntheticTakeWriter();
  /// Appends one BGR 8-bit image per camera (rig order, each image_height x image_width).
  void Add(const std::vector<cv::Mat>& images);
  /// Saves a camera's clean plate as background/<cam>.png.
  bool SetBackground(int camera, const cv::Mat& image, std::string* error);
  /// Closes the videos and writes take.json and the timestamps. Returns false on I/O failure.
  bool Finish(std::string* error);

 private:
  SyntheticTakeWriter() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
