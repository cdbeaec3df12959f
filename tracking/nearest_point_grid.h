#pragma once
/// Exact nearest-neighbour queries among 2-D points (e.g. projected outline vertices, pixels) on
/// a uniform grid of buckets: the same answer as a linear scan, ties included.

#include <Eigen/Core>
#include <vector>

namespace mvcap {

class NearestPointGrid {
 public:
  /// Buckets `points` (any units, e.g. pixels) into square cells of `cell_size` (> 0; about the
  /// typical query radius / 4 keeps a query to a few cells). Throws std::invalid_argument on a
  /// non-positive cell size or a non-finite point.
  NearestPointGrid(const std::vector<Eigen::Vector2d>& points, double cell_size);

  /// Index (into the constructor's `points`) of the point nearest to `query` whose squared
  /// distance is below `max_d2`; among equally near points the lowest index, as a linear scan
  /// keeping the first minimum finds. -1 when there is none (or no points).
  int Nearest(const Eigen::Vector2d& query, double max_d2) const;

 private:
  std::vector<Eigen::Vector2d> points_;
  double cell_size_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  int cols_ = 0, rows_ = 0;
  std::vector<int> cell_start_;  // (rows_ * cols_ + 1) offsets into order_
  std::vector<int> order_;       // point indices grouped by cell, ascending within a cell
};

}  // namespace mvcap
