#include "calibration/camera.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "calibration/distortion.h"

namespace mvcap {

void Camera::Check() const {
  if (image_width <= 0 || image_height <= 0)
    throw std::invalid_argument("camera '" + name + "': image size must be positive");
  const size_t n = dist.size();
  if (n != 0 && n != 4 && n != 5 && n != 8)
    throw std::invalid_argument("camera '" + name + "': dist must have 0, 4, 5 or 8 coefficients");
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 ||
      K(2, 2) != 1 || K(0, 1) != 0)
    throw std::invalid_argument("camera '" + name + "': K must be [fx 0 cx; 0 fy cy; 0 0 1]");
}

Eigen::Vector3d Camera::CenterInWorld() const { return cam_from_world.Inverse().translation; }

std::optional<Eigen::Vector2d> Camera::ProjectFromCam(const Eigen::Vector3d& x_in_cam) const {
  if (!(x_in_cam.z() > 1e-9)) return std::nullopt;
  const double intr[4] = {fx(), fy(), cx(), cy()};
  Eigen::Vector2d px;
  ProjectInCam(intr, dist.data(), static_cast<int>(dist.size()), x_in_cam.data(), px.data());
  return px;
}

std::optional<Eigen::Vector2d> Camera::Project(const Eigen::Vector3d& x_in_world) const {
  return ProjectFromCam(cam_from_world * x_in_world);
}

Eigen::MatrixX2d Camera::ProjectMany(const Eigen::MatrixX3d& x_in_world) const {
  Eigen::MatrixX2d out(x_in_world.rows(), 2);
  const Eigen::Matrix3d R = cam_from_world.rotation.toRotationMatrix();
  for (Eigen::Index i = 0; i < x_in_world.rows(); ++i) {
    const Eigen::Vector3d x_in_cam = R * x_in_world.row(i).transpose() + cam_from_world.translation;
    const auto px = ProjectFromCam(x_in_cam);
    if (px) {
      out.row(i) = px->transpose();
    } else {
      out.row(i).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  return out;
}

Eigen::Vector3d Camera::RayInCam(const Eigen::Vector2d& px) const {
  const double xd = (px.x() - cx()) / fx();
  const double yd = (px.y() - cy()) / fy();
  double x = xd, y = yd;
  const int n = static_cast<int>(dist.size());
  if (n > 0) {
    // Gauss-Newton on the forward model with a numeric 2x2 Jacobian: robust and accurate.
    for (int iter = 0; iter < 30; ++iter) {
      double fx0, fy0;
      DistortNormalized(dist.data(), n, x, y, &fx0, &fy0);
      const double ex = fx0 - xd, ey = fy0 - yd;
      if (std::abs(ex) + std::abs(ey) < 1e-15) break;
      const double h = 1e-7;
      double ax, ay, bx, by;
      DistortNormalized(dist.data(), n, x + h, y, &ax, &ay);
      DistortNormalized(dist.data(), n, x, y + h, &bx, &by);
      const double j00 = (ax - fx0) / h, j10 = (ay - fy0) / h;
      const double j01 = (bx - fx0) / h, j11 = (by - fy0) / h;
      const double det = j00 * j11 - j01 * j10;
      if (std::abs(det) < 1e-12) break;
      x -= (j11 * ex - j01 * ey) / det;
      y -= (-j10 * ex + j00 * ey) / det;
    }
  }
  return Eigen::Vector3d(x, y, 1.0).normalized();
}

Eigen::Vector3d Camera::RayInWorld(const Eigen::Vector2d& px) const {
  return cam_from_world.rotation.conjugate() * RayInCam(px);
}

bool Camera::InImage(const Eigen::Vector2d& px) const {
  return px.x() >= -0.5 && px.y() >= -0.5 && px.x() < image_width - 0.5 &&
         px.y() < image_height - 0.5;
}

}  // namespace mvcap
