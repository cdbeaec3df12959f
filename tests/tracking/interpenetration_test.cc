#include "tracking/interpenetration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "deform/skeleton.h"
#include "studio/body_generator.h"

namespace mvcap {
namespace {

// The template at a coarser lattice (the radii change by a few millimetres, the test by
// seconds), built once.
const SkinnedMesh& Body() {
  static const SkinnedMesh body = [] {
    BodyParams p = BodyParams::Template();
    p.grid_spacing_m = 0.025;
    p.target_triangles = 2000;
    return GenerateBody(p);
  }();
  return body;
}

const InterpenetrationModel& Model() {
  static const InterpenetrationModel model = InterpenetrationModel::FromTemplate(Body());
  return model;
}

int J(StandardJoint j) { return static_cast<int>(j); }

// Rest joints with the right elbow and wrist moved into the chest (5 cm in front of its axis).
Eigen::MatrixX3d ArmInChest() {
  Eigen::MatrixX3d joints = Body().skeleton.RestPositions();
  const Eigen::RowVector3d chest = joints.row(J(StandardJoint::kChest));
  joints.row(J(StandardJoint::kRightElbow)) = chest + Eigen::RowVector3d(-0.03, 0.05, 0.02);
  joints.row(J(StandardJoint::kRightWrist)) = chest + Eigen::RowVector3d(0.08, 0.12, 0.0);
  return joints;
}

TEST(Interpenetration, RadiiFitInsideTheTemplate) {
  const InterpenetrationModel& m = Model();
  // The template's chest is about 0.25 m deep and 0.35 m wide and its forearm about 0.08 m
  // thick: the tubes that fit inside them are at most half of that, and the chest is wider
  // than deep.
  EXPECT_GT(m.torso_half_depth_m, 0.04);
  EXPECT_LT(m.torso_half_depth_m, 0.125);
  EXPECT_GT(m.torso_half_width_m, m.torso_half_depth_m);
  EXPECT_LT(m.torso_half_width_m, 0.175);
  EXPECT_GT(m.arm_radius_m, 0.01);
  EXPECT_LT(m.arm_radius_m, 0.04);
  EXPECT_EQ(m.probes.size(), 10u);
  std::printf("torso half-width %.3f m, half-depth %.3f m, arm radius %.3f m\n",
              m.torso_half_width_m, m.torso_half_depth_m, m.arm_radius_m);
}

TEST(Interpenetration, RestPoseIsFreeAndAnElbowInTheChestCosts) {
  const InterpenetrationModel& m = Model();
  EXPECT_EQ(m.Evaluate(Body().skeleton.RestPositions(), nullptr, 1.0, nullptr, nullptr), 0.0);
  // The elbow probe alone: 3 cm to the right of the chest's axis and 5 cm in front (2 cm
  // above it, along the axis).
  const double a = m.torso_half_width_m + m.arm_radius_m, b = m.torso_half_depth_m + m.arm_radius_m;
  const double elbow_overlap = (1 - std::hypot(0.03 / a, 0.05 / b)) * b;
  ASSERT_GT(elbow_overlap, 0.01);
  EXPECT_GE(m.Evaluate(ArmInChest(), nullptr, 1.0, nullptr, nullptr),
            elbow_overlap * elbow_overlap);
}

TEST(Interpenetration, GaussNewtonGradientMatchesFiniteDifferencesAlongTheArm) {
  // Parameters: the joints' coordinates themselves (A = 3 #J; each Jacobian an identity block).
  // The tube's frame is held fixed in the derivative, so the comparison is over the joints
  // that move only the probes: the right elbow and wrist.
  const InterpenetrationModel& m = Model();
  const Eigen::MatrixX3d J0 = ArmInChest();
  const int nj = static_cast<int>(J0.rows()), nd = 3 * nj;
  std::vector<PointJacobian> dj(nj, PointJacobian::Zero(3, nd));
  for (int j = 0; j < nj; ++j) dj[j].middleCols<3>(3 * j).setIdentity();
  const double weight = 1e3;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nd, nd);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(nd);
  ASSERT_GT(m.Evaluate(J0, &dj, weight, &H, &g), 0);
  const double h = 1e-6;
  for (int d = 0; d < nd; ++d) {
    if (d / 3 != J(StandardJoint::kRightElbow) && d / 3 != J(StandardJoint::kRightWrist)) continue;
    Eigen::MatrixX3d P = J0, M = J0;
    P(d / 3, d % 3) += h;
    M(d / 3, d % 3) -= h;
    const double fd = (m.Evaluate(P, nullptr, weight, nullptr, nullptr) -
                       m.Evaluate(M, nullptr, weight, nullptr, nullptr)) /
                      (2 * h);
    // g is half the gradient (the tracker's normal equations); central differences of a
    // piecewise quadratic are exact up to rounding away from a probe's threshold.
    EXPECT_NEAR(2 * g[d], fd, 1e-5 * (1 + std::abs(fd))) << "joint " << d / 3 << " axis " << d % 3;
  }
  EXPECT_LT((H - H.transpose()).norm(), 1e-12);
}

}  // namespace
}  // namespace mvcap
