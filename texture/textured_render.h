#pragma once
/// Renders a textured (or vertex-coloured) mesh into a rig camera and compares it with that
/// camera's frame inside a mask: how a held-out view is measured.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>

#include "calibration/camera.h"
#include "texture/atlas.h"

namespace mvcap {

/// Renders the mesh with its atlas image (CV_8UC3, atlas.width x atlas.height, bilinear lookup)
/// into `camera`: `image` CV_8UC3 (black where empty), `mask` CV_8U (255 where the mesh covers
/// the pixel centre).
void RenderTextured(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                    const Atlas& atlas, const cv::Mat& atlas_image, cv::Mat* image, cv::Mat* mask);

/// Renders the mesh with per-vertex colours (#V x 3 BGR grey levels), interpolated.
void RenderVertexColours(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                         const Eigen::MatrixX3d& bgr, cv::Mat* image, cv::Mat* mask);

/// PSNR (dB, on BGR, peak 255) and SSIM (grey, 7x7 Gaussian windows of sigma 1.5, constants of
/// Wang et al. 2004) of `rendered` against `real` over the pixels where `mask` is nonzero.
struct ImageComparison {
  double psnr_db = 0;
  double ssim = 0;
  double mean_abs_grey = 0;  ///< mean |difference| of the grey images, grey levels
  int pixels = 0;
};
/// Throws std::invalid_argument on mismatched sizes or types (CV_8UC3 images, CV_8U mask).
ImageComparison CompareInMask(const cv::Mat& rendered, const cv::Mat& real, const cv::Mat& mask);

}  // namespace mvcap
