#pragma once
/// The camera model: pinhole + OpenCV distortion + pose (docs/conventions.md).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "calibration/rigid3.h"

namespace mvcap {

struct Camera {
  std::string name;
  int image_width = 0;   ///< pixels
  int image_height = 0;  ///< pixels
  /// Intrinsic matrix [fx 0 cx; 0 fy cy; 0 0 1], pixels; skew is not modelled (must be 0).
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  /// OpenCV order k1 k2 p1 p2 [k3 [k4 k5 k6]]: 0, 4, 5 or 8 coefficients.
  std::vector<double> dist;
  Rigid3d cam_from_world;

  /// Throws std::invalid_argument when sizes, K or dist are malformed.
  void Check() const;

  double fx() const { return K(0, 0); }
  double fy() const { return K(1, 1); }
  double cx() const { return K(0, 2); }
  double cy() const { return K(1, 2); }

  /// Camera centre in world coordinates, metres.
  Eigen::Vector3d CenterInWorld() const;
  /// Projects a world point to pixels (top-left pixel centre at (0,0)).
  /// Returns nullopt when the point is at or behind the camera (z_in_cam <= 1e-9 m).
  /// Points outside the image are still returned; use InImage() to test.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& x_in_world) const;
  /// Same, for a point already in the camera frame.
  std::optional<Eigen::Vector2d> ProjectFromCam(const Eigen::Vector3d& x_in_cam) const;
  /// Projects #P x 3 world points; rows that do not project get NaN. Output #P x 2.
  Eigen::MatrixX2d ProjectMany(const Eigen::MatrixX3d& x_in_world) const;
  /// Undistorts a pixel and returns the unit-length viewing ray in the camera frame (z > 0).
  /// Iterative inversion (converges for the distortion levels of real lenses, |k1| < 1).
  Eigen::Vector3d RayInCam(const Eigen::Vector2d& px) const;
  /// World-frame ray direction (unit) through a pixel; origin is CenterInWorld().
  Eigen::Vector3d RayInWorld(const Eigen::Vector2d& px) const;
  /// True when the pixel lies in [-0.5, width-0.5) x [-0.5, height-0.5).
  bool InImage(const Eigen::Vector2d& px) const;
};

}  // namespace mvcap
