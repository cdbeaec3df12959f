#include "tracking/pose_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <iostream>

#include "studio/fixtures.h"
#include "studio/motion.h"
#include "tests/tracking/synthetic_scene.h"

namespace mvcap {
namespace {

using testing::MotionParams;
using testing::RenderSilhouettes;
using testing::TemplateBody;
using testing::TestRig;

// Mean distance of the standard joints, metres.
double MeanJointError(const Eigen::MatrixX3d& a, const Eigen::MatrixX3d& b) {
  return (a - b).rowwise().norm().mean();
}

// Standing where the test motion's first frame stands, facing `heading_deg`, with the given
// joint angles (degrees) and every other angle 0.
Eigen::VectorXd StrideAt(const PoseSpace& space, double heading_deg,
                         std::initializer_list<std::pair<const char*, double>> angles_deg) {
  Eigen::VectorXd params = space.Zero();
  const Eigen::VectorXd standing = MotionParams(space, 0);
  for (const char* t : {"root_tx", "root_ty", "root_tz"})
    params[space.Find(t)] = standing[space.Find(t)];
  params[space.Find("root_rz")] = std::remainder(heading_deg * M_PI / 180, 2 * M_PI);
  for (const auto& [name, deg] : angles_deg) params[space.Find(name)] = deg * M_PI / 180;
  return params;
}

TEST(PoseTracker, InitializesFromTheVisualHull) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  PoseTracker tracker(body, rig.cameras, TrackerOptions());
  const Eigen::VectorXd truth = MotionParams(tracker.space(), 0);
  const Pose pose = tracker.space().ToPose(truth);
  const TrackFrameSummary s = tracker.Track(RenderSilhouettes(rig, body, pose));
  EXPECT_EQ(s.termination, TrackTermination::kInitialized) << s.BriefReport();
  const Eigen::MatrixX3d joints = JointPositions(body.skeleton, pose);
  // Initialization from scratch: within a few centimetres (the limbs still start at rest).
  constexpr double kMaxInitJointError = 0.04;
  EXPECT_LT(MeanJointError(tracker.Joints(), joints), kMaxInitJointError) << s.BriefReport();
  const double heading = tracker.params()[tracker.space().Find("root_rz")];
  EXPECT_NEAR(std::remainder(heading - truth[tracker.space().Find("root_rz")], 2 * M_PI), 0, 0.2);
}

// A walker in mid-stride (thighs 60 degrees apart, knees bent, arms swinging against the legs)
// at headings between the search's 30-degree steps: the initialization must find the heading.
// A torso-only ranking of the headings fails here (the legs' misfit dominates every heading's
// cost alike); the full fit per heading does not.
TEST(PoseTracker, InitializesAStrideAtAnyHeading) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  for (const double heading_deg : {20.0, 110.0, 200.0, 290.0}) {
    PoseTracker tracker(body, rig.cameras, TrackerOptions());
    const PoseSpace& space = tracker.space();
    const Eigen::VectorXd truth = StrideAt(space, heading_deg,
                                           {{"left_hip_flex", 35},
                                            {"right_hip_flex", -25},
                                            {"left_knee_flex", 15},
                                            {"right_knee_flex", 45},
                                            {"left_shoulder_flex", -25},
                                            {"right_shoulder_flex", 30},
                                            {"left_elbow_flex", 20},
                                            {"right_elbow_flex", 35}});
    const Pose pose = space.ToPose(truth);
    const TrackFrameSummary s = tracker.Track(RenderSilhouettes(rig, body, pose));
    ASSERT_EQ(s.termination, TrackTermination::kInitialized) << s.BriefReport();
    // A wrong heading puts the shoulders and hips 0.2-0.4 m off; a right one leaves the limbs
    // within a few centimetres (they start from rest or hanging).
    constexpr double kMaxHeadingError = 0.25;  // rad, under one search step (0.52)
    constexpr double kMaxInitJointError = 0.05;
    const double heading = tracker.params()[space.Find("root_rz")];
    EXPECT_NEAR(std::remainder(heading - truth[space.Find("root_rz")], 2 * M_PI), 0,
                kMaxHeadingError)
        << heading_deg << " deg";
    EXPECT_LT(MeanJointError(tracker.Joints(), JointPositions(body.skeleton, pose)),
              kMaxInitJointError)
        << heading_deg << " deg";
  }
}

// Tracks 12 frames of the test motion with 7 of the 8 cameras and checks the joint error, the
// IoU per camera and the held-out camera's IoU against the targets.
void ExpectTracksWithinTheTargets(const TrackerOptions& options) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  // Hold out the last camera: the tracker sees 7.
  std::vector<Camera> seen(rig.cameras.begin(), rig.cameras.end() - 1);
  const Camera& held_out = rig.cameras.back();
  PoseTracker tracker(body, seen, options);
  tracker.SetPose(MotionParams(tracker.space(), 0));
  constexpr int kFrames = 12;
  double sum_error = 0, worst_error = 0, sum_held = 0;
  std::vector<double> sum_iou(seen.size(), 0);
  for (int f = 1; f <= kFrames; ++f) {
    const Pose pose = tracker.space().ToPose(MotionParams(tracker.space(), f));
    std::vector<cv::Mat> masks = RenderSilhouettes(rig, body, pose);
    const cv::Mat held_mask = masks.back();
    masks.pop_back();
    const TrackFrameSummary s = tracker.Track(masks);
    ASSERT_TRUE(s.IsSolutionUsable()) << s.BriefReport();
    const double e = MeanJointError(tracker.Joints(), JointPositions(body.skeleton, pose));
    sum_error += e;
    worst_error = std::max(worst_error, e);
    for (size_t c = 0; c < seen.size(); ++c) sum_iou[c] += s.iou[c];
    sum_held += SilhouetteIoU(held_out, tracker.Vertices(), body.mesh.F, held_mask);
  }
  // The targets (the motion is inside the pose space and the silhouettes are exact).
  std::cerr << "mean " << sum_error / kFrames << " worst " << worst_error << " held "
            << sum_held / kFrames << "\n";
  EXPECT_LT(sum_error / kFrames, 0.020);
  EXPECT_LT(worst_error, 0.050);
  // Per camera the IoU measures 0.949-0.96 with the default weights (tuned for video
  // silhouettes, where they halve the joint error); fitting at half resolution caps it near
  // 0.95 on exact silhouettes, so the bound sits just below the 0.95.
  constexpr double kMinIoU = 0.945;
  for (size_t c = 0; c < seen.size(); ++c) EXPECT_GT(sum_iou[c] / kFrames, kMinIoU) << seen[c].name;
  EXPECT_GT(sum_held / kFrames, 0.92);
}

TEST(PoseTracker, TracksAMotionWithinTheTargetsAndPredictsAHeldOutCamera) {
  ExpectTracksWithinTheTargets(TrackerOptions());
}

// The same residuals minimized by Ceres' Levenberg-Marquardt meet the same targets.
TEST(PoseTracker, CeresSolverMeetsTheSameTargets) {
  TrackerOptions options;
  options.solver = TrackerOptions::Solver::kCeres;
  ExpectTracksWithinTheTargets(options);
}

TEST(PoseTracker, SkipsMissingAndEmptyCameras) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  PoseTracker tracker(body, rig.cameras, TrackerOptions());
  tracker.SetPose(MotionParams(tracker.space(), 0));
  const Pose pose = tracker.space().ToPose(MotionParams(tracker.space(), 1));
  std::vector<cv::Mat> masks = RenderSilhouettes(rig, body, pose);
  masks[2] = cv::Mat();  // missing frame
  masks[5].setTo(0);     // empty silhouette
  const TrackFrameSummary s = tracker.Track(masks);
  EXPECT_EQ(s.termination, TrackTermination::kTracked) << s.BriefReport();
  ASSERT_EQ(s.skipped.size(), 2u);
  EXPECT_EQ(s.skipped[0], "cam02: missing frame");
  EXPECT_EQ(s.skipped[1], "cam05: empty silhouette");
  EXPECT_TRUE(std::isnan(s.iou[2]));
  EXPECT_TRUE(std::isnan(s.iou[5]));
  EXPECT_GT(s.iou[0], 0.9);
  // No camera at all: the pose is kept and the summary says so.
  std::vector<cv::Mat> none(rig.cameras.size());
  const TrackFrameSummary s2 = tracker.Track(none);
  EXPECT_EQ(s2.termination, TrackTermination::kNoSilhouettes);
  EXPECT_FALSE(s2.IsSolutionUsable());
  EXPECT_THROW(tracker.Track(std::vector<cv::Mat>(2)), std::invalid_argument);
}

TEST(PoseTracker, ReinitializesAfterALostTrack) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  PoseTracker tracker(body, rig.cameras, TrackerOptions());
  tracker.SetPose(MotionParams(tracker.space(), 0));
  // The performer is suddenly 1.2 m away and turned: local tracking cannot follow.
  Eigen::VectorXd jump = MotionParams(tracker.space(), 1);
  jump[tracker.space().Find("root_tx")] += 1.2;
  jump[tracker.space().Find("root_rz")] += 1.5;
  const TrackFrameSummary s =
      tracker.Track(RenderSilhouettes(rig, body, tracker.space().ToPose(jump)));
  EXPECT_EQ(s.termination, TrackTermination::kReinitialized) << s.BriefReport();
  std::cerr << "heading " << tracker.params()[tracker.space().Find("root_rz")] << " truth "
            << jump[tracker.space().Find("root_rz")] << " err "
            << MeanJointError(tracker.Joints(),
                              JointPositions(body.skeleton, tracker.space().ToPose(jump)))
            << "\n";
  EXPECT_GT(s.MeanIoU(), 0.85) << s.BriefReport();
}

// A walker in mid-stride, tracked well for a few frames, whose pose then has the legs the wrong
// way round (the left thigh back where the right one is). Fitted from there the legs cannot pass
// through each other: the fit settles at IoU 0.80-0.93 (measured), above failure_iou (0.75) in
// every camera, so a failure test against that level alone never fires (the joints stay
// 310 mm off), but in several cameras more than failure_iou_drop below the level of the frames
// before: judged against its own history the frame fails, the recovery starts run and the legs
// swapped back win.
TEST(PoseTracker, RecoversFromLegsSwappedWithoutAnIoUBelowTheFailureLevel) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = TestRig();
  TrackerOptions options;
  for (const double heading_deg : {20.0, 110.0, 200.0, 290.0}) {
    PoseTracker tracker(body, rig.cameras, options);
    const PoseSpace& space = tracker.space();
    const Eigen::VectorXd truth = StrideAt(space, heading_deg,
                                           {{"left_hip_flex", 40},
                                            {"right_hip_flex", -30},
                                            {"left_knee_flex", 10},
                                            {"right_knee_flex", 50}});
    const Pose pose = space.ToPose(truth);
    const std::vector<cv::Mat> masks = RenderSilhouettes(rig, body, pose);
    tracker.SetPose(truth);
    for (int f = 0; f < options.failure_window; ++f) tracker.Track(masks);
    TrackerState lost = tracker.State();
    for (const char* dof : {"hip_flex", "knee_flex"})
      std::swap(lost.params[space.Find(std::string("left_") + dof)],
                lost.params[space.Find(std::string("right_") + dof)]);
    lost.has_previous = false;
    tracker.SetState(lost);
    const TrackFrameSummary s = tracker.Track(masks);
    const double error = MeanJointError(tracker.Joints(), JointPositions(body.skeleton, pose));
    std::printf("%g deg: %s (%s), %.3f s of recovery; joints %.1f mm from the truth\n", heading_deg,
                TerminationName(s.termination), s.recovery.c_str(), s.recovery_seconds,
                1e3 * error);
    EXPECT_TRUE(s.termination == TrackTermination::kRecovered ||
                s.termination == TrackTermination::kReinitialized)
        << s.BriefReport();
    // As well as the initialization from the visual hull (InitializesAStrideAtAnyHeading).
    constexpr double kMaxJointError = 0.05;
    EXPECT_LT(error, kMaxJointError) << heading_deg << " deg: " << s.BriefReport();
  }
}

TEST(TrackerOptions, CheckRejectsBadValues) {
  TrackerOptions o;
  o.fit_downsample = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = TrackerOptions();
  o.failure_iou = 2;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_NO_THROW(TrackerOptions().Check());
}

}  // namespace
}  // namespace mvcap

namespace mvcap {
namespace {

// The studio's own motion (not generated in the tracker's pose space) in the fixture rig,
// tracked from the visual-hull initialization on exact silhouettes.
TEST(PoseTracker, TracksTheStudioPerformanceFromExactSilhouettes) {
  const SkinnedMesh& body = TemplateBody();
  const Rig rig = MakeRingRig(FixtureOptions::DefaultRig());
  const std::vector<Pose> motion = PerformanceMotion(body.skeleton, 48, 25.0);
  PoseTracker tracker(body, rig.cameras, TrackerOptions());
  constexpr int kFrames = 16;
  double sum = 0, worst = 0;
  for (int f = 0; f < kFrames; ++f) {
    const TrackFrameSummary s = tracker.Track(RenderSilhouettes(rig, body, motion[f]));
    const double e = MeanJointError(tracker.Joints(), JointPositions(body.skeleton, motion[f]));
    std::cerr << "frame " << f << " error " << e << " " << s.BriefReport() << "\n";
    sum += e;
    worst = std::max(worst, e);
  }
  EXPECT_LT(sum / kFrames, 0.020);
  EXPECT_LT(worst, 0.050);
}

}  // namespace
}  // namespace mvcap
