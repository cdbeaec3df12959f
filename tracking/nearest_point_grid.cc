#include "tracking/nearest_point_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mvcap {

NearestPointGrid::NearestPointGrid(const std::vector<Eigen::Vector2d>& points, double cell_size)
    : points_(points), cell_size_(cell_size) {
  if (!(cell_size > 0)) throw std::invalid_argument("NearestPointGrid: cell size must be > 0");
  if (points.empty()) return;
  Eigen::Vector2d lo = points[0], hi = points[0];
  for (const Eigen::Vector2d& p : points) {
    if (!p.allFinite()) throw std::invalid_argument("NearestPointGrid: non-finite point");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  origin_ = lo;
  cols_ = static_cast<int>((hi.x() - lo.x()) / cell_size) + 1;
  rows_ = static_cast<int>((hi.y() - lo.y()) / cell_size) + 1;
  std::vector<int> cell_of(points.size());
  cell_start_.assign(static_cast<size_t>(rows_) * cols_ + 1, 0);
  for (size_t i = 0; i < points.size(); ++i) {
    const int cx = std::min(cols_ - 1, static_cast<int>((points[i].x() - lo.x()) / cell_size));
    const int cy = std::min(rows_ - 1, static_cast<int>((points[i].y() - lo.y()) / cell_size));
    cell_of[i] = cy * cols_ + cx;
    ++cell_start_[cell_of[i] + 1];
  }
  for (size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  order_.resize(points.size());
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t i = 0; i < points.size(); ++i) order_[fill[cell_of[i]]++] = static_cast<int>(i);
}

int NearestPointGrid::Nearest(const Eigen::Vector2d& query, double max_d2) const {
  if (points_.empty() || !(max_d2 > 0)) return -1;
  double best = max_d2;
  int best_index = -1;
  const int qx = static_cast<int>(std::floor((query.x() - origin_.x()) / cell_size_));
  const int qy = static_cast<int>(std::floor((query.y() - origin_.y()) / cell_size_));
  auto visit = [&](int cx, int cy) {
    if (cx < 0 || cy < 0 || cx >= cols_ || cy >= rows_) return;
    const int cell = cy * cols_ + cx;
    for (int k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
      const int i = order_[k];
      const double d2 = (points_[i] - query).squaredNorm();
      if (d2 < best || (d2 == best && best_index >= 0 && i < best_index)) best = d2, best_index = i;
    }
  };
  // Ring r holds the cells at Chebyshev distance r from the query's cell; every point beyond
  // ring r is at least r cells away, so the search stops once that bound exceeds the best.
  const int max_ring = std::max(cols_, rows_) + std::max(std::abs(qx), std::abs(qy));
  for (int r = 0; r <= max_ring; ++r) {
    const double bound = std::max(0, r - 1) * cell_size_;
    if (bound * bound > best) break;
    if (r == 0) {
      visit(qx, qy);
      continue;
    }
    for (int d = -r; d <= r; ++d) {
      visit(qx + d, qy - r);
      visit(qx + d, qy + r);
    }
    for (int d = -r + 1; d <= r - 1; ++d) {
      visit(qx - r, qy + d);
      visit(qx + r, qy + d);
    }
  }
  return best_index;
}

}  // namespace mvcap
