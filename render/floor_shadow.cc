#include "render/floor_shadow.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "calibration/camera.h"
#include "render/rasterizer.h"

namespace mvcap {
namespace {

// Separable Gaussian blur with zero borders in plain scalar code (sums in a fixed order), so the
// result does not depend on OpenCV's SIMD dispatch or threading.
void GaussianBlurZeroBorder(double sigma, cv::Mat* map) {
  const int radius = static_cast<int>(std::ceil(3.5 * sigma));
  std::vector<float> kernel(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i) sum += std::exp(-0.5 * i * i / (sigma * sigma));
  for (int i = -radius; i <= radius; ++i)
    kernel[i + radius] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)) / sum);
  const int rows = map->rows, cols = map->cols;
  cv::Mat tmp(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const float* in = map->ptr<float>(r);
    float* out = tmp.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      float acc = 0;
      for (int k = std::max(-radius, -c); k <= std::min(radius, cols - 1 - c); ++k)
        acc += kernel[k + radius] * in[c + k];
      out[c] = acc;
    }
  }
  for (int r = 0; r < rows; ++r) {
    float* out = map->ptr<float>(r);
    std::fill(out, out + cols, 0.0f);
    for (int k = std::max(-radius, -r); k <= std::min(radius, rows - 1 - r); ++k) {
      const float w = kernel[k + radius];
      const float* in = tmp.ptr<float>(r + k);
      for (int c = 0; c < cols; ++c) out[c] += w * in[c];
    }
  }
}

}  // namespace

FloorShadow::FloorShadow(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                         const Eigen::Vector3d& lamp, double blur_m, double cell_m) {
  if (!(blur_m > 0) || !(cell_m > 0) || !(lamp.z() > 0) || !lamp.allFinite())
    throw std::invalid_argument("FloorShadow: needs blur_m > 0, cell_m > 0 and a lamp above z = 0");
  constexpr double kNearM = 0.01;
  double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x;
  double min_y = min_x, max_y = -min_x;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const double h = lamp.z() - V(i, 2);  // distance below the lamp
    if (!(h >= kNearM)) continue;
    const double s = lamp.z() / h;  // floor point = lamp + s * (v - lamp)
    const double fx = lamp.x() + s * (V(i, 0) - lamp.x());
    const double fy = lamp.y() + s * (V(i, 1) - lamp.y());
    min_x = std::min(min_x, fx);
    max_x = std::max(max_x, fx);
    min_y = std::min(min_y, fy);
    max_y = std::max(max_y, fy);
  }
  if (!(min_x <= max_x)) return;
  const double margin = 4.0 * blur_m + 2.0 * cell_m;
  cell_m_ = cell_m;
  x0_m_ = min_x - margin;
  y1_m_ = max_y + margin;
  const int cols =
      std::min(4096, static_cast<int>(std::ceil((max_x + margin - x0_m_) / cell_m)) + 1);
  const int rows =
      std::min(4096, static_cast<int>(std::ceil((y1_m_ - (min_y - margin)) / cell_m)) + 1);

  // The lamp as a camera looking down: x_cam = x - lamp.x, y_cam = -(y - lamp.y), z_cam =
  // lamp.z - z. A floor point (x, y, 0) lands at column (x - x0) / cell, row (y1 - y) / cell.
  Camera lamp_camera;
  lamp_camera.name = "shadow-lamp";
  lamp_camera.image_width = cols;
  lamp_camera.image_height = rows;
  const double f = lamp.z() / cell_m;
  lamp_camera.K << f, 0, (lamp.x() - x0_m_) / cell_m, 0, f, (y1_m_ - lamp.y()) / cell_m, 0, 0, 1;
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  lamp_camera.cam_from_world = Rigid3d(R, -(R * lamp));
  RasterOptions options;
  options.near_m = kNearM;
  cv::Mat mask;
  RasterizeSilhouette(lamp_camera, V, F, options, &mask);
  mask.convertTo(map_, CV_32F, 1.0 / 255.0);
  const double sigma_cells = blur_m / cell_m;
  GaussianBlurZeroBorder(sigma_cells, &map_);
}

double FloorShadow::At(double x_m, double y_m) const {
  if (map_.empty()) return 0.0;
  const double u = (x_m - x0_m_) / cell_m_, v = (y1_m_ - y_m) / cell_m_;
  if (!(u >= 0) || !(v >= 0) || u > map_.cols - 1 || v > map_.rows - 1) return 0.0;
  const int c = std::min(static_cast<int>(u), map_.cols - 2);
  const int r = std::min(static_cast<int>(v), map_.rows - 2);
  if (c < 0 || r < 0) return 0.0;  // 1-pixel map
  const double a = u - c, b = v - r;
  const float* r0 = map_.ptr<float>(r);
  const float* r1 = map_.ptr<float>(r + 1);
  return (1 - b) * ((1 - a) * r0[c] + a * r0[c + 1]) + b * ((1 - a) * r1[c] + a * r1[c + 1]);
}

Eigen::Vector4d FloorShadow::BoundsM() const {
  if (map_.empty()) return Eigen::Vector4d(1, 1, 0, 0);
  return Eigen::Vector4d(x0_m_, y1_m_ - (map_.rows - 1) * cell_m_,
                         x0_m_ + (map_.cols - 1) * cell_m_, y1_m_);
}

}  // namespace mvcap
