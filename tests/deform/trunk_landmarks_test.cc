// The trunk landmarks of deform/trunk_landmarks.h on a synthetic body whose crotch and armpits
// are known: a trunk cylinder on two leg cylinders, with two arms hanging 40 degrees out from
// the trunk's sides (an A-pose), and the same body with the arms pressed to the trunk.

#include "deform/trunk_landmarks.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

namespace mvcap {
namespace {

// Surface samples of a cylinder from a to b of radius r, `per_m2` samples per square metre.
void AddCylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r, int per_m2,
                 std::mt19937* rng, std::vector<Eigen::Vector3d>* out) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d axis = (b - a).normalized();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  const int n = static_cast<int>(per_m2 * 2 * M_PI * r * (b - a).norm());
  for (int i = 0; i < n; ++i) {
    const double t = u(*rng), phi = 2 * M_PI * u(*rng);
    out->push_back(a + t * (b - a) + r * (std::cos(phi) * e1 + std::sin(phi) * e2));
  }
}

// The body (x left, y front, z up, floor at 0, 1.7 m tall): a trunk from the crotch (0.80 m)
// to the shoulders' top (1.45 m), a neck and head above; legs (radius 0.07 m, centres 0.09 m
// from the mid-plane, inner surfaces 0.02 m apart) up to the crotch; the arms from the top of
// the trunk's side, hanging arm_out_deg out from the vertical.
struct SyntheticBody {
  Eigen::MatrixX3d samples;
  double crotch_z, armpit_lateral;
};

constexpr double kTrunkHalfWidthM = 0.16, kArmRadiusM = 0.045, kShoulderZM = 1.40;

SyntheticBody MakeBody(double arm_out_deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Eigen::Vector3d> p;
  const int density = 40000;
  // The trunk: an elliptic-ish cylinder approximated by a circle of the trunk's half width,
  // from the crotch (0.80 m) to the shoulders; the neck and head as a thin cylinder above.
  AddCylinder({0, 0, 0.80}, {0, 0, kShoulderZM + 0.05}, kTrunkHalfWidthM, density, &rng, &p);
  AddCylinder({0, 0, kShoulderZM + 0.05}, {0, 0, 1.70}, 0.07, density, &rng, &p);
  // The legs: their inner surfaces 0.02 m apart (centres 0.09 m from the mid-plane).
  for (double side : {1.0, -1.0})
    AddCylinder({side * 0.09, 0, 0.0}, {side * 0.09, 0, 0.80}, 0.07, density, &rng, &p);
  // The arms: from a shoulder at the trunk's side, 0.6 m long, arm_out_deg from the vertical.
  const double a = arm_out_deg * M_PI / 180.0;
  for (double side : {1.0, -1.0}) {
    const Eigen::Vector3d shoulder(side * (kTrunkHalfWidthM + kArmRadiusM), 0, kShoulderZM + 0.05);
    const Eigen::Vector3d dir(side * std::sin(a), 0, -std::cos(a));
    AddCylinder(shoulder, shoulder + 0.6 * dir, kArmRadiusM, density, &rng, &p);
  }
  SyntheticBody body;
  body.samples.resize(p.size(), 3);
  for (size_t i = 0; i < p.size(); ++i) body.samples.row(i) = p[i].transpose();
  body.crotch_z = 0.80;
  // The trunk's side and the arm's inner surface part at the trunk's side.
  body.armpit_lateral = kTrunkHalfWidthM;
  return body;
}

// Slices are 0.006 x 1.7 m = 10 mm thick, stepped by 5 mm: a landmark is good to about two
// slices; the armpit's apex lies between the trunk's side and the arm's inner surface, whose
// gap closes within one arm radius of the trunk.
constexpr double kHeightToleranceM = 0.02;
constexpr double kLateralToleranceM = kArmRadiusM;

TEST(TrunkLandmarks, FindsCrotchAndArmpitsOfAnAPose) {
  const SyntheticBody body = MakeBody(40.0, 3);
  const TrunkLandmarks t = FindTrunkLandmarks(body.samples, Eigen::Vector3d::UnitX(), 0.0, {});
  ASSERT_TRUE(t.has_crotch);
  EXPECT_NEAR(t.crotch.z(), body.crotch_z, kHeightToleranceM);
  EXPECT_NEAR(t.crotch.x(), 0.0, 1e-12);
  for (int side = 0; side < 2; ++side) {
    ASSERT_TRUE(t.has_armpit[side]) << side;
    const double sign = side == 0 ? 1.0 : -1.0;
    EXPECT_NEAR(sign * t.armpit[side].x(), body.armpit_lateral, kLateralToleranceM) << side;
    // Where the arm's inner surface (one radius in from its axis, 40 deg from the vertical)
    // leaves the trunk's side: the axis starts one radius out, so its inner surface starts at
    // the side, at the trunk's top.
    EXPECT_LT(t.armpit[side].z(), kShoulderZM + 0.05) << side;
    EXPECT_GT(t.armpit[side].z(), kShoulderZM - 0.10) << side;
  }
}

TEST(TrunkLandmarks, FindsNoArmpitWithArmsPressedToTheTrunk) {
  // Arms hanging straight down along the trunk's sides touch it all along: no gap opens.
  const SyntheticBody body = MakeBody(0.0, 4);
  const TrunkLandmarks t = FindTrunkLandmarks(body.samples, Eigen::Vector3d::UnitX(), 0.0, {});
  EXPECT_FALSE(t.has_armpit[0]) << t.armpit[0].transpose();
  EXPECT_FALSE(t.has_armpit[1]);
  EXPECT_TRUE(t.has_crotch);
}

TEST(TrunkLandmarkOptions, RejectsBadValues) {
  TrunkLandmarkOptions o;
  o.slice = 0.0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = {};
  o.armpit_lo = 0.9;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
