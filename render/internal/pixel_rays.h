#pragma once
/// Exact per-pixel viewing rays for many pixels: Camera::RayInCam with a warm start. Internal to
/// render/ (the scene's image formation and the planar textures): not installed.

#include <Eigen/Core>

#include "calibration/camera.h"

namespace mvcap {

/// Inverts a camera's distortion for pixels visited in scan order. Each call runs Newton
/// iterations on the forward model (calibration/distortion.h) from `guess` (a neighbouring
/// pixel's answer makes it converge in 2-3 iterations) until the reprojection residual is below
/// 1e-12 px; if that fails it falls back to Camera::RayInCam. Deterministic.
class PixelUndistorter {
 public:
  explicit PixelUndistorter(const Camera& camera);
  /// Normalized undistorted coordinates (x, y) of pixel `px` (top-left pixel centre (0, 0)):
  /// the camera-frame ray is (x, y, 1). `guess` may be the previous answer, or
  /// (px - c) / f for a cold start.
  Eigen::Vector2d Normalized(const Eigen::Vector2d& px, const Eigen::Vector2d& guess) const;
  /// Cold-start guess for a pixel: ((px.x - cx) / fx, (px.y - cy) / fy).
  Eigen::Vector2d Guess(const Eigen::Vector2d& px) const;

 private:
  const Camera* camera_;
  double fx_, fy_, cx_, cy_;
};

}  // namespace mvcap
