#pragma once
// Cameras shared by the render tests.

#include <Eigen/Geometry>

#include "calibration/camera.h"

namespace mvcap::testing {

// A 640 x 480 camera with real (barrel) lens distortion, at the world origin looking along +z
// unless a pose is given.
inline Camera DistortedCamera(const Rigid3d& cam_from_world = Rigid3d()) {
  Camera camera;
  camera.name = "test-cam";
  camera.image_width = 640;
  camera.image_height = 480;
  camera.K << 520.0, 0, 322.3, 0, 518.5, 241.7, 0, 0, 1;
  camera.dist = {-0.28, 0.09, 0.0008, -0.0005, -0.012};
  camera.cam_from_world = cam_from_world;
  return camera;
}

// A camera looking from `eye` at `target` (world z up), OpenCV axes.
inline Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return Rigid3d(R, -(R * eye));
}

}  // namespace mvcap::testing
