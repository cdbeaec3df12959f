#include "deform/bone_rotation_regions.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace mvcap {
namespace {

// A straight two-bone limb along x (joint 0 at the origin, 1 at 0.4 m, 2 at 0.8 m) and a short
// side bone from joint 0 along +y (joint 3 at 0.05 m, shorter than min_bone_m).
struct Limb {
  Eigen::MatrixX3d joints =
      (Eigen::MatrixX3d(4, 3) << 0, 0, 0, 0.4, 0, 0, 0.8, 0, 0, 0, 0.05, 0).finished();
  std::vector<int> parents = {-1, 0, 1, 0};
  // One marker on each long bone's surface half-way along it (radius 0.05 m).
  std::vector<int> marker_joints = {0, 1};
  Eigen::MatrixX3d marker_positions =
      (Eigen::MatrixX3d(2, 3) << 0.2, 0.05, 0, 0.6, 0.05, 0).finished();
};

// Points on the limb's surface (radius 0.05 m) at the given x, on its -y side (away from the
// side bone).
Eigen::MatrixX3d SurfaceAt(const std::vector<double>& xs) {
  Eigen::MatrixX3d P(static_cast<Eigen::Index>(xs.size()), 3);
  for (size_t i = 0; i < xs.size(); ++i) P.row(static_cast<Eigen::Index>(i)) << xs[i], -0.05, 0;
  return P;
}

TEST(BoneRotationRegions, MiddleOfEachMarkedBoneTakesItsMarker) {
  const Limb limb;
  // Bone 0-1 spans x 0..0.4, bone 1-2 x 0.4..0.8; the default middle is 0.2..0.8 of each.
  const Eigen::MatrixX3d P = SurfaceAt({0.1, 0.2, 0.3, 0.39, 0.41, 0.5, 0.6, 0.7, 0.79});
  const std::vector<int> region =
      BoneRotationRegions(P, limb.joints, limb.parents, limb.marker_joints, limb.marker_positions);
  const std::vector<int> expected = {0, 0, 0, -1, -1, 1, 1, 1, -1};
  EXPECT_EQ(region, expected);
}

TEST(BoneRotationRegions, FractionsSetTheRigidMiddle) {
  const Limb limb;
  BoneRotationRegionOptions options;
  options.start_fraction = 0.4;
  options.end_fraction = 0.6;
  const Eigen::MatrixX3d P = SurfaceAt({0.1, 0.2, 0.3, 0.6});
  const std::vector<int> region = BoneRotationRegions(
      P, limb.joints, limb.parents, limb.marker_joints, limb.marker_positions, options);
  const std::vector<int> expected = {-1, 0, -1, 1};
  EXPECT_EQ(region, expected);
}

TEST(BoneRotationRegions, UnmarkedOrAmbiguousPointsStayFree) {
  Limb limb;
  // Only the second bone is marked: the first bone's middle stays free.
  limb.marker_joints = {1};
  limb.marker_positions = limb.marker_positions.bottomRows(1).eval();
  EXPECT_EQ(BoneRotationRegions(SurfaceAt({0.2, 0.6}), limb.joints, limb.parents,
                                limb.marker_joints, limb.marker_positions),
            (std::vector<int>{-1, 0}));
  // A point about as far from a bone of another joint as from its closest bone is ambiguous.
  const Limb full;
  Eigen::MatrixX3d between(1, 3);
  between << 0.3, 0.0, 0.3;  // 0.3 m from bone 0-1 and from bone 1-2's start
  EXPECT_EQ(BoneRotationRegions(between, full.joints, full.parents, full.marker_joints,
                                full.marker_positions),
            (std::vector<int>{-1}));
}

TEST(BoneRotationRegions, RejectsBadArguments) {
  const Limb limb;
  BoneRotationRegionOptions options;
  options.start_fraction = 0.6;
  options.end_fraction = 0.4;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = {};
  options.ambiguity_ratio = 0.5;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  EXPECT_THROW(BoneRotationRegions(SurfaceAt({0.2}), limb.joints, {-1, 0}, limb.marker_joints,
                                   limb.marker_positions),
               std::invalid_argument);
  EXPECT_THROW(BoneRotationRegions(SurfaceAt({0.2}), limb.joints, limb.parents, {0, 7},
                                   limb.marker_positions),
               std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
