// The synthetic operator's board path (studio/board_path.h).

#include "studio/board_path.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "studio/fixtures.h"

namespace mvcap {
namespace {

// The close-ups come last, one per camera in turn: each lies at the requested distance from its
// camera, in its view, tilted away from facing it by the requested angle range.
TEST(BoardPath, CloseUpsFaceEachCameraTiltedAtTheirDistance) {
  const FixtureOptions fo;
  const Rig rig = MakeRingRig(fo.rig);
  BoardPathOptions o = fo.board_path;
  ASSERT_GT(o.close_ups_per_camera, 0);
  const std::vector<Rigid3d> path = MakeBoardPath(rig, fo.board, o);
  ASSERT_EQ(static_cast<int>(path.size()), o.frames);
  const int n = static_cast<int>(rig.cameras.size());
  const int first = o.frames - o.close_ups_per_camera * n;
  const Eigen::Vector3d centre_in_board(0.5 * fo.board.SizeM().x(), 0.5 * fo.board.SizeM().y(), 0);
  for (int f = first; f < o.frames; ++f) {
    const Camera& cam = rig.cameras[(f - first) % n];
    const Eigen::Vector3d centre = path[f] * centre_in_board;
    const double d = (centre - cam.CenterInWorld()).norm();
    EXPECT_GE(d, o.close_up_min_m - 1e-9) << f;
    EXPECT_LE(d, o.close_up_max_m + 1e-9) << f;
    const auto px = cam.Project(centre);
    ASSERT_TRUE(px.has_value()) << f;
    EXPECT_TRUE(cam.InImage(*px)) << f;
    // The printed side (board -z) points back towards the camera, tilted by the given range.
    const Eigen::Vector3d normal = path[f].rotation * -Eigen::Vector3d::UnitZ();
    const double tilt_deg =
        std::acos(std::clamp(normal.dot((cam.CenterInWorld() - centre).normalized()), -1.0, 1.0)) *
        180 / M_PI;
    EXPECT_GE(tilt_deg, o.close_up_min_tilt_deg - 1e-6) << f;
    EXPECT_LE(tilt_deg, o.close_up_max_tilt_deg + 1e-6) << f;
  }
  // More close-ups than frames: a contract error.
  o.frames = o.close_ups_per_camera * n;
  EXPECT_THROW(MakeBoardPath(rig, fo.board, o), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
