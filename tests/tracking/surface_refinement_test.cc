#include "tracking/surface_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "render/mesh_normals.h"
#include "tests/tracking/synthetic_scene.h"
#include "tracking/pose_space.h"

namespace mvcap {
namespace {

using testing::MotionParams;
using testing::RenderSilhouettes;
using testing::TemplateBody;
using testing::TestRig;

/// The template with every torso vertex (pelvis, spine, chest labels) moved out along its rest
/// normal by `offset_m`: a performer with a thicker trunk than the template's.
SkinnedMesh ThickerTrunk(const SkinnedMesh& body, double offset_m) {
  SkinnedMesh out = body;
  const Eigen::MatrixX3d n = ComputeVertexNormals(body.mesh.V, body.mesh.F);
  for (int i = 0; i < body.num_vertices(); ++i)
    if (body.labels[i] == static_cast<int>(StandardJoint::kSpine) ||
        body.labels[i] == static_cast<int>(StandardJoint::kChest))
      out.mesh.V.row(i) += offset_m * n.row(i);
  return out;
}

TEST(RefineSurface, GrowsTheTrunkWhereThePerformerIsThicker) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  constexpr double kTrunkOffsetM = 0.015;
  const SkinnedMesh performer = ThickerTrunk(body, kTrunkOffsetM);
  const PoseSpace space = PoseSpace::Standard(body.skeleton);
  std::vector<std::vector<cv::Mat>> masks;
  std::vector<Pose> poses;
  for (int f = 0; f < 4; ++f) {
    poses.push_back(space.ToPose(MotionParams(space, 3 * f)));
    masks.push_back(RenderSilhouettes(rig, performer, poses.back()));
  }
  SkinnedMesh refined;
  SurfaceRefineSummary summary;
  std::string error;
  ASSERT_TRUE(RefineSurface(body, rig.cameras, masks, poses, SurfaceRefineOptions(), &refined,
                            &summary, &error))
      << error;
  std::cerr << summary.BriefReport() << "\n";
  EXPECT_GT(summary.final_iou, summary.initial_iou);
  // The offset along the rest normal, averaged over the trunk's outline-facing vertices (sides,
  // front and back; the top and bottom faces are never on an outline), and over the limbs.
  const Eigen::MatrixX3d n = ComputeVertexNormals(body.mesh.V, body.mesh.F);
  double trunk = 0, limbs = 0;
  int nt = 0, nl = 0;
  for (int i = 0; i < body.num_vertices(); ++i) {
    const double d = (refined.mesh.V.row(i) - body.mesh.V.row(i)).dot(n.row(i));
    const int l = body.labels[i];
    if ((l == static_cast<int>(StandardJoint::kSpine) ||
         l == static_cast<int>(StandardJoint::kChest)) &&
        std::abs(n(i, 2)) < 0.3)
      trunk += d, ++nt;
    if (l == static_cast<int>(StandardJoint::kLeftKnee) ||
        l == static_cast<int>(StandardJoint::kRightKnee))
      limbs += d, ++nl;
  }
  trunk /= nt, limbs /= nl;
  std::cerr << "trunk offset " << 1000 * trunk << " mm, shins " << 1000 * limbs << " mm\n";
  // Half a pixel of outline quantization (the walk's step) at 3 m and f = 800 px is ~2 mm per
  // observation; the median over views and the smoothing towards the unobserved top of the trunk
  // lose some more: at least half of the offset must be recovered, and the shins, which match,
  // must move by less than a third of it.
  EXPECT_GT(trunk, 0.5 * kTrunkOffsetM);
  EXPECT_LT(trunk, 1.3 * kTrunkOffsetM);
  EXPECT_LT(std::abs(limbs), kTrunkOffsetM / 3);
}

TEST(RefineSurfaceAndPoses, RefittedPosesLetTheSurfaceFitCloser) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  constexpr double kTrunkOffsetM = 0.015;
  const SkinnedMesh performer = ThickerTrunk(body, kTrunkOffsetM);
  const PoseSpace space = PoseSpace::Standard(body.skeleton);
  // The poses a fit with the unrefined template hands over: the root 2 cm off sideways (about
  // 5 px at 3 m and f = 800 px) and the chest turned by 0.1 rad.
  constexpr double kRootErrorM = 0.02;
  std::vector<std::vector<cv::Mat>> masks;
  std::vector<Eigen::VectorXd> truth, given;
  for (int f = 0; f < 4; ++f) {
    truth.push_back(MotionParams(space, 3 * f));
    masks.push_back(RenderSilhouettes(rig, performer, space.ToPose(truth.back())));
    given.push_back(truth.back());
    given.back()[space.Find("root_tx")] += kRootErrorM;
    given.back()[space.Find("chest_twist")] += 0.1;
  }
  const auto root_error = [&](const std::vector<Eigen::VectorXd>& params) {
    double sum = 0;
    for (size_t f = 0; f < params.size(); ++f) {
      Eigen::Vector3d d;
      for (int k = 0; k < 3; ++k) {
        const int i = space.Find(std::string("root_t") + "xyz"[k]);
        d[k] = params[f][i] - truth[f][i];
      }
      sum += d.norm() / params.size();
    }
    return sum;
  };
  const auto fit = [&](int pose_rounds, std::vector<Eigen::VectorXd>* params) {
    SurfaceRefineOptions options;
    options.pose_rounds = pose_rounds;
    SkinnedMesh refined;
    SurfaceRefineSummary summary;
    std::string error;
    EXPECT_TRUE(RefineSurfaceAndPoses(body, rig.cameras, masks, TrackerOptions(), params, options,
                                      &refined, &summary, &error))
        << error;
    std::cerr << pose_rounds << " fit(s): " << summary.BriefReport() << ", root error "
              << 1000 * root_error(*params) << " mm\n";
    return summary.final_iou;
  };
  std::vector<Eigen::VectorXd> once = given, alternated = given;
  const double iou_once = fit(1, &once), iou_alternated = fit(3, &alternated);
  // One fit leaves the poses as given and bends the surface around their error (IoU 0.938 when
  // measured); with the poses re-fitted between three fits the root moves towards the truth
  // (16 mm left of 20: a few LM iterations per re-fit, which also share the error with the hips
  // and the temporal prior towards the given pose) and the outlines fit more closely (0.971).
  EXPECT_NEAR(root_error(once), kRootErrorM, 1e-12);
  EXPECT_LT(root_error(alternated), 0.9 * kRootErrorM);
  EXPECT_GT(iou_alternated, iou_once + 0.01);
}

TEST(RefineSurface, RejectsMismatchedInput) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  SkinnedMesh refined;
  std::string error;
  EXPECT_FALSE(
      RefineSurface(body, rig.cameras, {}, {}, SurfaceRefineOptions(), &refined, nullptr, &error));
  EXPECT_NE(error.find("no frames"), std::string::npos);
  SurfaceRefineOptions bad;
  bad.step = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
