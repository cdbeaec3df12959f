#include "render/internal/pixel_rays.h"

#include <algorithm>
#include <cmath>

#include "calibration/distortion.h"

namespace mvcap {

PixelUndistorter::PixelUndistorter(const Camera& camera)
    : camera_(&camera), fx_(camera.fx()), fy_(camera.fy()), cx_(camera.cx()), cy_(camera.cy()) {}

Eigen::Vector2d PixelUndistorter::Guess(const Eigen::Vector2d& px) const {
  return Eigen::Vector2d((px.x() - cx_) / fx_, (px.y() - cy_) / fy_);
}

Eigen::Vector2d PixelUndistorter::Normalized(const Eigen::Vector2d& px,
                                             const Eigen::Vector2d& guess) const {
  const int n = static_cast<int>(camera_->dist.size());
  const double xd = (px.x() - cx_) / fx_, yd = (px.y() - cy_) / fy_;
  if (n == 0) return Eigen::Vector2d(xd, yd);
  const double* dist = camera_->dist.data();
  const double tol = 1e-12 / std::max(fx_, fy_);
  double x = guess.x(), y = guess.y();
  for (int iter = 0; iter < 20; ++iter) {
    double fx0, fy0;
    DistortNormalized(dist, n, x, y, &fx0, &fy0);
    const double ex = fx0 - xd, ey = fy0 - yd;
    if (std::abs(ex) + std::abs(ey) < tol) return Eigen::Vector2d(x, y);
    const double h = 1e-7;
    double ax, ay, bx, by;
    DistortNormalized(dist, n, x + h, y, &ax, &ay);
    DistortNormalized(dist, n, x, y + h, &bx, &by);
    const double j00 = (ax - fx0) / h, j10 = (ay - fy0) / h;
    const double j01 = (bx - fx0) / h, j11 = (by - fy0) / h;
    const double det = j00 * j11 - j01 * j10;
    if (!(std::abs(det) > 1e-12)) break;
    x -= (j11 * ex - j01 * ey) / det;
    y -= (-j10 * ex + j00 * ey) / det;
  }
  const Eigen::Vector3d ray = camera_->RayInCam(px);
  return Eigen::Vector2d(ray.x() / ray.z(), ray.y() / ray.z());
}

}  // namespace mvcap
