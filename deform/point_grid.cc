#include "deform/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mvcap {

PointGrid::PointGrid(const Eigen::MatrixX3d& P, double cell) : P_(P), cell_(cell) {
  if (P.rows() == 0) throw std::invalid_argument("PointGrid: no points");
  if (!(cell > 0)) throw std::invalid_argument("PointGrid: cell must be > 0");
  origin_ = P.colwise().minCoeff().transpose();
  const Eigen::Vector3d extent = P.colwise().maxCoeff().transpose() - origin_;
  for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, static_cast<int>(extent[k] / cell) + 1);
  const int buckets = dims_.prod();
  std::vector<int> bucket_of(P.rows());
  std::vector<int> count(buckets + 1, 0);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    Eigen::Vector3i c;
    for (int k = 0; k < 3; ++k)
      c[k] = std::clamp(static_cast<int>((P(i, k) - origin_[k]) / cell), 0, dims_[k] - 1);
    bucket_of[i] = Bucket(c.x(), c.y(), c.z());
    ++count[bucket_of[i] + 1];
  }
  for (int b = 0; b < buckets; ++b) count[b + 1] += count[b];
  start_ = count;
  order_.resize(P.rows());
  for (Eigen::Index i = 0; i < P.rows(); ++i) order_[count[bucket_of[i]]++] = static_cast<int>(i);
}

double PointGrid::Nearest(const Eigen::Vector3d& q, int* index) const {
  Eigen::Vector3i c;
  for (int k = 0; k < 3; ++k)
    c[k] = std::clamp(static_cast<int>(std::floor((q[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
  double best = std::numeric_limits<double>::infinity();
  int best_i = -1;
  const int max_r = dims_.maxCoeff();
  for (int r = 0; r <= max_r; ++r) {
    // Buckets not searched yet are r or more cells away (Chebyshev): their points are at least
    // (r - 1) * cell from q.
    if (best_i >= 0 && best <= (r - 1) * cell_) break;
    for (int z = c.z() - r; z <= c.z() + r; ++z) {
      if (z < 0 || z >= dims_.z()) continue;
      for (int y = c.y() - r; y <= c.y() + r; ++y) {
        if (y < 0 || y >= dims_.y()) continue;
        const bool inner_yz = std::abs(z - c.z()) < r && std::abs(y - c.y()) < r;
        for (int x = c.x() - r; x <= c.x() + r; x += (inner_yz ? 2 * r : 1)) {
          if (x >= 0 && x < dims_.x()) {
            const int b = Bucket(x, y, z);
            for (int k = start_[b]; k < start_[b + 1]; ++k) {
              const int i = order_[k];
              const double d = (P_.row(i).transpose() - q).squaredNorm();
              if (d < best * best || best_i < 0) {
                best = std::sqrt(d);
                best_i = i;
              }
            }
          }
          if (r == 0) break;
        }
      }
    }
  }
  if (index) *index = best_i;
  return best;
}

}  // namespace mvcap
