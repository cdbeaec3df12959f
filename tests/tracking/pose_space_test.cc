#include "tracking/pose_space.h"

#include <gtest/gtest.h>

#include <random>

#include "studio/body_generator.h"

namespace mvcap {
namespace {

PoseSpace Space() { return PoseSpace::Standard(BodySkeleton(BodyParams::Template())); }

TEST(PoseSpace, HasAboutFortyDofsWithLimits) {
  const PoseSpace space = Space();
  EXPECT_EQ(space.num_dofs(), 37);
  for (const PoseDof& d : space.dofs()) {
    if (d.kind == PoseDof::Kind::kJointRotation) {
      EXPECT_LT(d.lower, d.upper) << d.name;
      EXPECT_LE(d.upper - d.lower, 2 * M_PI) << d.name;
    }
  }
  EXPECT_GE(space.Find("left_knee_flex"), 0);
  EXPECT_EQ(space.Find("left_knee_swing"), -1);  // the knee is a hinge
}

TEST(PoseSpace, BasesAreRotations) {
  const PoseSpace space = Space();
  for (int j = 0; j < space.skeleton().num_joints(); ++j) {
    const Eigen::Matrix3d& B = space.basis(j);
    EXPECT_LT((B.transpose() * B - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(B.determinant(), 1.0, 1e-12);
  }
}

TEST(PoseSpace, FromPoseInvertsToPose) {
  const PoseSpace space = Space();
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd p(space.num_dofs());
    for (int i = 0; i < space.num_dofs(); ++i) {
      const PoseDof& d = space.dofs()[i];
      const double lo = std::isfinite(d.lower) ? d.lower : -1.0;
      const double hi = std::isfinite(d.upper) ? d.upper : 1.0;
      // Half the range keeps every joint's rotation vector below pi (no wrap-around).
      p[i] = 0.5 * std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    // Root rotation vectors beyond pi wrap; keep them inside.
    for (const char* n : {"root_rx", "root_ry", "root_rz"}) p[space.Find(n)] *= 0.9;
    const Eigen::VectorXd back = space.FromPose(space.ToPose(p));
    EXPECT_LT((back - p).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
  }
}

TEST(PoseSpace, FlexionMovesKneeForwardAndShinBackward) {
  const PoseSpace space = Space();
  const Skeleton& s = space.skeleton();
  Eigen::VectorXd p = space.Zero();
  p[space.Find("left_hip_flex")] = 0.5;
  p[space.Find("left_knee_flex")] = 1.0;
  const Eigen::MatrixX3d rest = s.RestPositions();
  const Eigen::MatrixX3d posed = JointPositions(s, space.ToPose(p));
  const int knee = s.Find("left_knee"), ankle = s.Find("left_ankle");
  EXPECT_GT(posed(knee, 1), rest(knee, 1) + 0.1);  // thigh raised forward (+y)
  EXPECT_LT(posed(ankle, 1), posed(knee, 1));      // shin folds back
}

TEST(PoseSpace, ClampHonoursLimits) {
  const PoseSpace space = Space();
  Eigen::VectorXd p = space.Zero();
  const int knee = space.Find("right_knee_flex");
  p[knee] = -1.0;  // hyperextension
  EXPECT_DOUBLE_EQ(space.Clamp(p)[knee], space.dofs()[knee].lower);
  EXPECT_THROW(space.ToPose(Eigen::VectorXd::Zero(3)), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
