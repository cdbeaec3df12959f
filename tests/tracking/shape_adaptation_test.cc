#include "tracking/shape_adaptation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "tests/tracking/synthetic_scene.h"

namespace mvcap {
namespace {

using testing::MotionParams;
using testing::RenderSilhouettes;
using testing::TemplateBody;
using testing::TestRig;

TEST(ApplyShape, IdentityReturnsTheTemplate) {
  const SkinnedMesh& body = TemplateBody();
  const SkinnedMesh same = ApplyShape(body, ShapeParams());
  // Each vertex is a weighted sum of its own position: exact up to rounding of a few terms.
  constexpr double kRoundingM = 1e-12;
  EXPECT_LT((same.mesh.V - body.mesh.V).cwiseAbs().maxCoeff(), kRoundingM);
  EXPECT_LT((same.skeleton.RestPositions() - body.skeleton.RestPositions()).cwiseAbs().maxCoeff(),
            kRoundingM);
}

TEST(ApplyShape, ScalesBonesAndGirthsWhereTold) {
  const SkinnedMesh& body = TemplateBody();
  ShapeParams shape;
  SetShapeGroup(static_cast<int>(ShapeGroup::kShinLength), 1.1, &shape);
  SetShapeGroup(static_cast<int>(ShapeGroup::kTorsoGirth), 1.2, &shape);
  const SkinnedMesh shaped = ApplyShape(body, shape);
  EXPECT_NO_THROW(shaped.Check());
  const int knee = static_cast<int>(StandardJoint::kLeftKnee);
  const int ankle = static_cast<int>(StandardJoint::kLeftAnkle);
  // The shin (knee -> ankle) is 10% longer; the thigh is unchanged.
  EXPECT_NEAR(shaped.skeleton.rest_offsets[ankle].norm(),
              1.1 * body.skeleton.rest_offsets[ankle].norm(), 1e-12);
  EXPECT_NEAR(shaped.skeleton.rest_offsets[knee].norm(), body.skeleton.rest_offsets[knee].norm(),
              1e-12);
  // A vertex riding (almost) only on the spine moves 20% further from the spine's axis, which
  // is within 3 degrees of vertical: up to 1% of weight on a neighbour whose map moves the
  // vertex by at most ~0.2 m leaves 2 mm, the tilt 0.2 mm.
  const int spine = static_cast<int>(StandardJoint::kSpine);
  const Eigen::Vector3d p = body.skeleton.RestPositions().row(spine).transpose();
  int checked = 0;
  for (int i = 0; i < body.num_vertices(); ++i) {
    if (body.labels[i] != spine || body.weight_joints(i, 0) != spine || body.weights(i, 0) < 0.99)
      continue;
    const Eigen::Vector3d a = body.mesh.V.row(i).transpose() - p;
    const Eigen::Vector3d b = shaped.mesh.V.row(i).transpose() - p;  // the spine joint stays
    EXPECT_NEAR(b.head<2>().norm(), 1.2 * a.head<2>().norm(), 2.5e-3) << i;
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // The surface stays one sheet: no face turns over. (Edges do stretch where the torso girth
  // moves the hips apart: the crotch edges, 2 cm long, open by up to 2 x 0.2 x 0.095 m.)
  const Eigen::MatrixX3d& V0 = body.mesh.V;
  const Eigen::MatrixX3d& V1 = shaped.mesh.V;
  int flipped = 0;
  for (int f = 0; f < body.mesh.F.rows(); ++f) {
    const Eigen::RowVector3i t = body.mesh.F.row(f);
    const Eigen::Vector3d n0 =
        (V0.row(t[1]) - V0.row(t[0])).cross(V0.row(t[2]) - V0.row(t[0])).transpose();
    const Eigen::Vector3d n1 =
        (V1.row(t[1]) - V1.row(t[0])).cross(V1.row(t[2]) - V1.row(t[0])).transpose();
    if (n0.dot(n1) <= 0) ++flipped;
  }
  EXPECT_EQ(flipped, 0);
  ShapeParams bad;
  bad.girth_scale[0] = 3.0;
  EXPECT_THROW(ApplyShape(body, bad), std::invalid_argument);
}

TEST(AdaptShape, RecoversLongerLegsAndAThickerTorso) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  ShapeParams truth;
  SetShapeGroup(static_cast<int>(ShapeGroup::kThighLength), 1.08, &truth);
  SetShapeGroup(static_cast<int>(ShapeGroup::kShinLength), 1.08, &truth);
  SetShapeGroup(static_cast<int>(ShapeGroup::kTorsoGirth), 1.10, &truth);
  const SkinnedMesh performer = ApplyShape(body, truth);
  // Track the performer's first frames with the unadapted template, as TrackTake would.
  PoseTracker tracker(body, rig.cameras, TrackerOptions());
  constexpr int kFrames = 6;
  std::vector<std::vector<cv::Mat>> masks;
  std::vector<Eigen::VectorXd> poses;
  tracker.SetPose(MotionParams(tracker.space(), 0));
  for (int f = 0; f < kFrames; ++f) {
    masks.push_back(RenderSilhouettes(
        rig, performer, tracker.space().ToPose(MotionParams(tracker.space(), 2 * f))));
    tracker.Track(masks.back());
    poses.push_back(tracker.params());
  }
  const std::vector<Eigen::VectorXd> tracked = poses;
  ShapeAdaptSummary summary;
  std::string error;
  ASSERT_TRUE(AdaptShape(body, rig.cameras, masks, &poses, ShapeAdaptOptions(), &summary, &error))
      << error;
  std::cerr << summary.BriefReport() << "\n";
  for (int g = 0; g < kNumShapeGroups; ++g)
    std::cerr << ShapeGroupName(g) << " truth " << GetShapeGroup(g, truth) << " estimate "
              << GetShapeGroup(g, summary.shape) << "\n";
  // The poses tracked with the template compensate part of the shape and the re-fits do not
  // undo all of it, so the bound is half the injected 8-10%: a search that did nothing fails
  // it on three groups, and no untouched group may drift by as much.
  constexpr double kMaxScaleError = 0.04;
  for (int g = 0; g < kNumShapeGroups; ++g)
    EXPECT_NEAR(GetShapeGroup(g, summary.shape), GetShapeGroup(g, truth), kMaxScaleError)
        << ShapeGroupName(g);
  // Full-resolution IoU: the adapted body in the re-fitted poses against the template in the
  // poses tracked with it (what the tracker reaches without adaptation).
  const SkinnedMesh adapted = ApplyShape(body, summary.shape);
  double before = 0, after = 0;
  for (int f = 0; f < kFrames; ++f) {
    const Eigen::MatrixX3d Vb = SkinVertices(body, tracker.space().ToPose(tracked[f]));
    const Eigen::MatrixX3d Va = SkinVertices(adapted, tracker.space().ToPose(poses[f]));
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      before += SilhouetteIoU(rig.cameras[c], Vb, body.mesh.F, masks[f][c]);
      after += SilhouetteIoU(rig.cameras[c], Va, body.mesh.F, masks[f][c]);
    }
  }
  before /= kFrames * rig.cameras.size();
  after /= kFrames * rig.cameras.size();
  std::cerr << "full-res IoU template " << before << " adapted " << after << "\n";
  // Measured 0.910 -> 0.985; require a clear gain (0.01), not a fragile figure.
  EXPECT_GT(after, before + 0.01);
}

TEST(AdaptShape, RejectsBadInput) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  std::vector<Eigen::VectorXd> poses;
  std::string error;
  EXPECT_FALSE(AdaptShape(body, rig.cameras, {}, &poses, ShapeAdaptOptions(), nullptr, &error));
  EXPECT_EQ(error, "AdaptShape: no frames");
  std::vector<std::vector<cv::Mat>> empty(1, std::vector<cv::Mat>(rig.cameras.size()));
  poses.push_back(PoseSpace::Standard(body.skeleton).Zero());
  EXPECT_FALSE(AdaptShape(body, rig.cameras, empty, &poses, ShapeAdaptOptions(), nullptr, &error));
  EXPECT_EQ(error, "AdaptShape: no usable silhouette in any frame");
  ShapeAdaptOptions o;
  o.min_scale = 1.1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
