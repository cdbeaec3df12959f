#include "deform/template_rotations.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

// A cylinder along x bent at x = 0.3 (a hard kink: points beyond rotate rigidly by the angle).
Eigen::MatrixX3d Kinked(const Eigen::MatrixX3d& P, double angle) {
  Eigen::MatrixX3d out = P;
  const Eigen::Vector3d pivot(0.3, 0, 0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    if (P(i, 0) > 0.3) out.row(i) = (pivot + R * (P.row(i).transpose() - pivot)).transpose();
  return out;
}

TEST(TemplateMarkerRotations, RigidPartsGiveTheirOwnRotation) {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  testing::MakeCylinder(0.6, 0.05, 31, 12, &V, &F);
  // Markers on ring 5 (x = 0.1, unmoved) and ring 25 (x = 0.5, rotated), away from the kink.
  const std::vector<int> markers = {5 * 12 + 0, 5 * 12 + 6, 25 * 12 + 3, 25 * 12 + 9};
  TemplateMarkerRotations rotations;
  std::string error;
  ASSERT_TRUE(rotations.Precompute(V, F, markers, {}, &error)) << error;
  const double angle = 2.5;  // past 90 degrees, below 180
  const Eigen::MatrixX4d q = rotations.Compute(Kinked(V, angle));
  ASSERT_EQ(q.rows(), 4);
  const Eigen::Quaterniond expected(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()));
  // Rounding of a 3x3 SVD.
  constexpr double kTolerance = 1e-9;
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(q(k, 0), 1.0, kTolerance) << "marker " << k;
  for (int k = 2; k < 4; ++k)
    EXPECT_LT(
        (q.row(k) - Eigen::RowVector4d(expected.w(), expected.x(), expected.y(), expected.z()))
            .norm(),
        kTolerance)
        << "marker " << k;
}

TEST(TemplateMarkerRotations, RefusesAMarkerWithoutFaces) {
  Eigen::MatrixX3d V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5;
  Eigen::MatrixX3i F(1, 3);
  F << 0, 1, 2;
  TemplateMarkerRotations rotations;
  std::string error;
  EXPECT_TRUE(rotations.Precompute(V, F, {0}, {}, &error)) << error;
  EXPECT_FALSE(rotations.Precompute(V, F, {3}, {}, &error));
  EXPECT_NE(error.find("marker 0"), std::string::npos) << error;
  EXPECT_THROW(rotations.Precompute(V, F, {4}, {}, &error), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
