#pragma once
/// Nearest-neighbour queries on a fixed point set through a uniform grid of buckets.

#include <Eigen/Core>
#include <vector>

namespace mvcap {

class PointGrid {
 public:
  /// P: #P x 3 points (any units); cell: bucket edge length in the same units (> 0). Throws
  /// std::invalid_argument on an empty set or a non-positive cell.
  PointGrid(const Eigen::MatrixX3d& P, double cell);
  /// Distance from q to the nearest point; its row index in *index when given. Exact (the
  /// search widens shell by shell until no closer bucket can remain).
  double Nearest(const Eigen::Vector3d& q, int* index = nullptr) const;

 private:
  Eigen::MatrixX3d P_;
  Eigen::Vector3d origin_;
  double cell_;
  Eigen::Vector3i dims_;
  std::vector<int> start_;  ///< bucket b holds order_[start_[b] .. start_[b + 1])
  std::vector<int> order_;
  int Bucket(int x, int y, int z) const { return (z * dims_.y() + y) * dims_.x() + x; }
};

}  // namespace mvcap
