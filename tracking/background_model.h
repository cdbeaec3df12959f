#pragma once
/// Per-camera background models for silhouette extraction: a clean plate, or the per-pixel
/// temporal median of a take's frames when there is no plate.

#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

namespace mvcap {

/// The expected colour of every pixel when nobody is in the scene.
struct BackgroundModel {
  cv::Mat mean_bgr;  ///< CV_32FC3, image_height x image_width, BGR grey levels 0..255
  /// Noise of one colour channel of the background, grey levels (1 sigma), estimated from the
  /// plate's fine-scale residual or from the spread of the median's samples. Informative only:
  /// the silhouette extractor re-estimates the noise in every frame.
  double noise_sigma = 0;
  std::string source;  ///< "plate" or "median"

  bool empty() const { return mean_bgr.empty(); }
};

/// Background from a clean plate (BGR 8-bit, any size > 0). Throws std::invalid_argument on an
/// empty or non-CV_8UC3 image.
BackgroundModel BackgroundFromPlate(const cv::Mat& plate_bgr);

/// Background as the per-pixel, per-channel median of `frames` (BGR 8-bit, all the same size,
/// at least one). A performer who moves is removed where each pixel is background in more than
/// half of the frames; one who stands still stays in the model (pass frames spread over the take).
/// Throws std::invalid_argument on no frames or mismatched sizes/types.
BackgroundModel BackgroundFromMedian(const std::vector<cv::Mat>& frames);

}  // namespace mvcap
