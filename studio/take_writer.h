#pragma once
/// Writes rendered framesets as a take folder (docs/conventions.md), deterministically.

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"
#include "capture/video_writer.h"

namespace mvcap {

/// How a synthetic take's videos are encoded.
enum class SyntheticVideo {
  /// cam<NN>.avi through cv::VideoWriter: MJPEG at OpenCV's default quality (rate-controlled to
  /// about 1 bit per pixel, about 41 dB PSNR); colour (bgr8) only.
  kOpenCvAvi,
  /// cam<NN>.mkv through capture/video_writer.h with SyntheticTakeOptions::video, bit-exact.
  kMkv,
};

struct SyntheticTakeOptions {
  double fps = 25.0;
  /// "bgr8" or "mono8". mono8 stores the BGR images given to Add() as 8-bit grey
  /// (cv::COLOR_BGR2GRAY, the conversion the board detector applies to colour frames).
  std::string pixel_format = "bgr8";
  SyntheticVideo container = SyntheticVideo::kOpenCvAvi;
  /// kMkv: codec and MJPEG quality. fps comes from `fps` above; the writer sets bit_exact and
  /// turns flush_every_frame off.
  VideoWriterOptions video;

  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// Writes cam<NN>.avi or cam<NN>.mkv (SyntheticVideo; single-threaded and deterministic, so the
/// bytes depend only on the frames and the FFmpeg version), timestamps/<cam>.csv
/// (frame * 1e9 / fps ns), background/<cam>.png (when SetBackground is called) and take.json
/// into `dir` (which must exist). Frames are written as they are added.
class SyntheticTakeWriter {
 public:
  /// Opens one video per rig camera. Returns nullptr with a message naming the file on failure.
  static std::unique_ptr<SyntheticTakeWriter> Open(const std::string& dir, const Rig& rig,
                                                   const SyntheticTakeOptions& options,
                                                   std::string* error);
  ~SyntheticTakeWriter();
  /// Appends one BGR 8-bit image per camera (rig order, each image_height x image_width).
  void Add(const std::vector<cv::Mat>& images);
  /// Saves a camera's clean plate (BGR 8-bit) as background/<cam>.png, grey in a mono8 take.
  bool SetBackground(int camera, const cv::Mat& image, std::string* error);
  /// Closes the videos and writes take.json and the timestamps. Returns false on I/O failure
  /// (including a failed frame write of Add(), named by file).
  bool Finish(std::string* error);

 private:
  SyntheticTakeWriter() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
