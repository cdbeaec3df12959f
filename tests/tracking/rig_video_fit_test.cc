// FitRigToTake: a rig calibrated at 1088x1920 fitted to a video resampled to 1080x1920 projects
// every point where the resampling moved it; too large differences are errors.

#include "tracking/rig_video_fit.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

// The projection is linear in K after distortion, so the only error is double rounding of
// pixel coordinates around 1e3: 1e-9 px is generous.
constexpr double kProjectionTolerancePx = 1e-9;

Camera PortraitCamera(const std::string& name) {
  Camera c;
  c.name = name;
  c.image_width = 1088;
  c.image_height = 1920;
  c.K << 1681.24, 0, 532.97, 0, 1681.07, 948.14, 0, 0, 1;
  c.dist = {-0.046183, 0.139983, 0.000608, 0.00069, 0.0};
  c.cam_from_world =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
              Eigen::Vector3d(0.1, -0.2, 3.0));
  return c;
}

Take TakeWith(int width, int height) {
  Take take;
  TakeCamera tc;
  tc.name = "cam01";
  tc.width = width;
  tc.height = height;
  tc.video = "cam01.mp4";
  take.cameras.push_back(tc);
  return take;
}

TEST(FitRigToTake, ResampledVideoMovesProjectionsByTheScale) {
  Rig rig;
  rig.cameras = {PortraitCamera("cam01"), PortraitCamera("cam02")};
  const Rig before = rig;
  std::vector<std::string> notes;
  std::string error;
  ASSERT_TRUE(FitRigToTake(TakeWith(1080, 1920), RigVideoFitOptions{}, &rig, &notes, &error))
      << error;
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("cam01"), std::string::npos);
  EXPECT_EQ(rig.cameras[0].image_width, 1080);
  EXPECT_EQ(rig.cameras[0].image_height, 1920);
  EXPECT_EQ(rig.cameras[0].dist, before.cameras[0].dist);
  EXPECT_EQ(rig.cameras[1].K, before.cameras[1].K);  // not in the take: untouched
  const double s = 1080.0 / 1088.0;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int projected = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d x = DrawVector<3>([&] { return u(rng); });
    const auto a = before.cameras[0].Project(x), b = rig.cameras[0].Project(x);
    ASSERT_EQ(a.has_value(), b.has_value());
    if (!a) continue;
    ++projected;
    EXPECT_NEAR(b->x(), (a->x() + 0.5) * s - 0.5, kProjectionTolerancePx);
    EXPECT_NEAR(b->y(), a->y(), kProjectionTolerancePx);
  }
  EXPECT_GT(projected, 100);
}

TEST(FitRigToTake, SameSizeChangesNothing) {
  Rig rig;
  rig.cameras = {PortraitCamera("cam01")};
  std::vector<std::string> notes;
  std::string error;
  ASSERT_TRUE(FitRigToTake(TakeWith(1088, 1920), RigVideoFitOptions{}, &rig, &notes, &error));
  EXPECT_TRUE(notes.empty());
  EXPECT_EQ(rig.cameras[0].K, PortraitCamera("cam01").K);
}

TEST(FitRigToTake, LargeDifferenceFailsNamingTheCamera) {
  Rig rig;
  rig.cameras = {PortraitCamera("cam01")};
  std::string error;
  EXPECT_FALSE(FitRigToTake(TakeWith(640, 480), RigVideoFitOptions{}, &rig, nullptr, &error));
  EXPECT_NE(error.find("cam01"), std::string::npos) << error;
  EXPECT_EQ(rig.cameras[0].image_width, 1088);  // unchanged on failure
  RigVideoFitOptions bad;
  bad.max_relative_change = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
