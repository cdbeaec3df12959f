#include "tracking/nearest_point_grid.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

// The linear scan the grid must reproduce: the first point with the smallest squared distance
// below max_d2.
int LinearScan(const std::vector<Eigen::Vector2d>& points, const Eigen::Vector2d& q,
               double max_d2) {
  double best = max_d2;
  int index = -1;
  for (size_t i = 0; i < points.size(); ++i) {
    const double d2 = (points[i] - q).squaredNorm();
    if (d2 < best) best = d2, index = static_cast<int>(i);
  }
  return index;
}

TEST(NearestPointGrid, AgreesWithALinearScanTiesIncluded) {
  std::mt19937 rng(3);
  // Integer pixel coordinates make many exact ties (and duplicate points); queries also fall
  // outside the points' bounding box.
  std::uniform_int_distribution<int> coord(0, 200), query(-60, 260);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<Eigen::Vector2d> points(50 + 40 * trial);
    for (auto& p : points) {
      const double x = coord(rng);
      p = Eigen::Vector2d(x, coord(rng) / 2);
    }
    for (double cell : {1.0, 8.0, 33.0}) {
      const NearestPointGrid grid(points, cell);
      for (int k = 0; k < 200; ++k) {
        const Eigen::Vector2d q = DrawVector<2>([&] { return query(rng); });
        for (double max_d2 : {25.0, 3600.0, 1e9})
          ASSERT_EQ(grid.Nearest(q, max_d2), LinearScan(points, q, max_d2))
              << "trial " << trial << " cell " << cell << " query " << q.transpose();
      }
    }
  }
}

TEST(NearestPointGrid, HandlesNoPointsAndRejectsBadInput) {
  const NearestPointGrid empty({}, 4.0);
  EXPECT_EQ(empty.Nearest(Eigen::Vector2d(1, 2), 1e9), -1);
  EXPECT_THROW(NearestPointGrid({Eigen::Vector2d(0, 0)}, 0.0), std::invalid_argument);
  EXPECT_THROW(NearestPointGrid({Eigen::Vector2d(std::nan(""), 0)}, 1.0), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
