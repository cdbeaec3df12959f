// The limb sections of deform/limb_profile.h on synthetic limbs whose joints are known: a
// bent arm of two cones (an elbow bend), a straight leg whose thigh tapers into a knee of
// constant width, and a narrowing wrist before a wider hand.

#include "deform/limb_profile.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace mvcap {
namespace {

// Surface samples of a truncated cone from a (radius ra) to b (radius rb), `per_m` samples per
// metre of length, seeded.
void AddCone(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double ra, double rb, int per_m,
             std::mt19937* rng, std::vector<Eigen::Vector3d>* out) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Eigen::Vector3d axis = (b - a).normalized();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  const int n = static_cast<int>(per_m * (b - a).norm());
  for (int i = 0; i < n; ++i) {
    const double t = u(*rng), phi = 2 * M_PI * u(*rng);
    const double r = ra + t * (rb - ra);
    out->push_back(a + t * (b - a) + r * (std::cos(phi) * e1 + std::sin(phi) * e2));
  }
}

Eigen::MatrixX3d ToMatrix(const std::vector<Eigen::Vector3d>& points) {
  Eigen::MatrixX3d P(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) P.row(i) = points[i].transpose();
  return P;
}

// Sections are 12 mm slices: a joint read from them is good to about one slice.
constexpr double kSliceM = 0.012;
constexpr double kJointToleranceM = 2 * kSliceM;

TEST(LimbProfile, BentArmFindsTheElbowAtTheBend) {
  std::mt19937 rng(3);
  const Eigen::Vector3d shoulder(0, 0, 0), elbow(0.28, 0, -0.05), wrist(0.28 + 0.2, 0.17, -0.08);
  std::vector<Eigen::Vector3d> points;
  AddCone(shoulder, elbow, 0.045, 0.037, 30000, &rng, &points);
  AddCone(elbow, wrist, 0.037, 0.025, 30000, &rng, &points);
  // Sliced along the straight line from the shoulder to the wrist, as the registration does.
  LimbProfileOptions options;
  options.slice_m = kSliceM;
  const LimbProfile profile = ComputeLimbProfile(ToMatrix(points), {shoulder, wrist}, options);
  const double length = (wrist - shoulder).norm();
  AxisLine upper, lower;
  int split = -1;
  double bend_deg = 0.0;
  ASSERT_TRUE(FitBentAxis(profile, profile.SliceAt(0.15 * length), profile.SliceAt(0.95 * length),
                          profile.SliceAt(0.35 * length), profile.SliceAt(0.65 * length),
                          options.min_samples, &upper, &lower, &split, &bend_deg));
  const double true_bend =
      std::acos((elbow - shoulder).normalized().dot((wrist - elbow).normalized())) * 180 / M_PI;
  EXPECT_NEAR(bend_deg, true_bend, 5.0);
  EXPECT_LT((NearestPointOfLines(upper, lower) - elbow).norm(), kJointToleranceM);
}

TEST(LimbProfile, StraightLegTaperEndsAboveTheKnee) {
  std::mt19937 rng(5);
  // A thigh tapering from 8 to 5 cm radius over 0.36 m, a knee of constant 5 cm radius
  // (0.10 m, the joint in its middle), a calf widening to 5.5 cm, then narrowing to the ankle.
  const Eigen::Vector3d hip(0, 0, 0.9), taper_end(0, 0, 0.54), knee(0, 0, 0.49),
      knee_end(0, 0, 0.44), calf(0, 0, 0.34), ankle(0, 0, 0.08);
  std::vector<Eigen::Vector3d> points;
  AddCone(hip, taper_end, 0.08, 0.05, 40000, &rng, &points);
  AddCone(taper_end, knee_end, 0.05, 0.05, 40000, &rng, &points);
  AddCone(knee_end, calf, 0.05, 0.055, 40000, &rng, &points);
  AddCone(calf, ankle, 0.055, 0.03, 40000, &rng, &points);
  LimbProfileOptions options;
  options.slice_m = kSliceM;
  const LimbProfile profile = ComputeLimbProfile(ToMatrix(points), {hip, ankle}, options);
  const double length = (ankle - hip).norm();
  const int k = TaperEndSlice(profile, 0.3 * length, 0.65 * length, options.min_samples, 0.05);
  ASSERT_GE(k, 0);
  EXPECT_NEAR(profile.ArcLength(k), (taper_end - hip).norm(), kJointToleranceM);
  // One section radius past the taper's end is the knee.
  const int joint = profile.SliceAt(profile.ArcLength(k) + profile.radius_m[k]);
  EXPECT_LT((profile.centre[joint] - knee).norm(), kJointToleranceM);
}

TEST(LimbProfile, NarrowestSectionIsTheWrist) {
  std::mt19937 rng(7);
  const Eigen::Vector3d elbow(0, 0, 0), wrist(0.25, 0, 0), hand_mid(0.30, 0, 0), tip(0.43, 0, 0);
  std::vector<Eigen::Vector3d> points;
  AddCone(elbow, wrist, 0.04, 0.022, 40000, &rng, &points);
  AddCone(wrist, hand_mid, 0.022, 0.035, 40000, &rng, &points);
  AddCone(hand_mid, tip, 0.035, 0.02, 40000, &rng, &points);
  LimbProfileOptions options;
  options.slice_m = kSliceM;
  const LimbProfile profile = ComputeLimbProfile(ToMatrix(points), {elbow, tip}, options);
  const int k = NarrowestSlice(profile, 0.18, 0.32, options.min_samples, false);
  ASSERT_GE(k, 0);
  EXPECT_LT((profile.centre[k] - wrist).norm(), kJointToleranceM);
  // The radius of a cone's section is its radius (samples on a circle around the centre).
  EXPECT_NEAR(profile.radius_m[k], 0.022, 0.004);
}

TEST(LimbProfile, RejectsBadOptions) {
  LimbProfileOptions options;
  options.slice_m = 0.0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  EXPECT_THROW(ComputeLimbProfile(Eigen::MatrixX3d::Zero(10, 3), {Eigen::Vector3d::Zero()},
                                  LimbProfileOptions()),
               std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
