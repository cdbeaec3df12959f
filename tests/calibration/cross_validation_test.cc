// Cross-validation of a rig calibration on the synthetic ring (three neighbouring cameras; corner
// noise kRingNoisePx): the halves of one rig agree within their reported std, and a camera whose
// focal length changes between the halves is found, named and its std scaled up.

#include "calibration/cross_validation.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/support/calibration_ring.h"

namespace mvcap {
namespace {

// Three neighbouring ring cameras: enough for a rig, and quick.
std::vector<Camera> ThreeCameras(std::mt19937* rng) {
  std::vector<Camera> cams = RingCameras(rng);
  cams.resize(3);
  return cams;
}

// `first` followed by `second` (same cameras) as one take.
TakeDetections Concatenate(const std::vector<Camera>& cams, const TakeDetections& first,
                           const TakeDetections& second) {
  TakeDetections det = NoDetections(cams, static_cast<int>(first.num_frames + second.num_frames));
  for (size_t c = 0; c < cams.size(); ++c) {
    std::copy(first.per_camera[c].begin(), first.per_camera[c].end(), det.per_camera[c].begin());
    std::copy(second.per_camera[c].begin(), second.per_camera[c].end(),
              det.per_camera[c].begin() + first.num_frames);
  }
  return det;
}

// Starts at the truth (the intrinsics stay free): the optimum does not depend on the start, and
// calibrateCamera's initialization would be most of the run time.
RigCalibrationOptions StartAtTruth(const std::vector<Camera>& truth) {
  RigCalibrationOptions options;
  for (const Camera& t : truth) options.initial_intrinsics.cameras.push_back(t);
  return options;
}

TEST(CrossValidation, HalvesOfOneRigAgreeWithinTheirStd) {
  std::mt19937 rng(21);
  const Board board = RingBoard();
  const std::vector<Camera> truth = ThreeCameras(&rng);
  std::vector<Rigid3d> wfb;
  const TakeDetections det = Observe(board, truth, 120, &rng, &wfb);
  const RigCalibrationOptions options = StartAtTruth(truth);
  Rig rig;
  RigCalibrationSummary s;
  std::string error;
  ASSERT_TRUE(CalibrateRig(board, det, options, &rig, &s, &error)) << error;
  const RigCalibrationSummary before = s;
  CrossValidationSummary cv;
  ASSERT_TRUE(CrossValidateRig(board, det, options, rig, CrossValidationOptions(), &s, &cv))
      << cv.message;
  std::printf("%s\n", cv.BriefReport().c_str());
  ASSERT_EQ(cv.cameras.size(), truth.size());
  EXPECT_GT(cv.split_frame, 0);
  EXPECT_LT(cv.split_frame, det.num_frames);
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraCrossValidation& r = cv.cameras[c];
    // fx fy cx cy, and the pose for all but the gauge.
    EXPECT_EQ(r.z.size(), c == 0 ? 4u : 6u) << r.name;
    EXPECT_TRUE(r.consistent) << r.name << " ratio " << r.ratio;
    EXPECT_EQ(r.scale, 1.0) << r.name;
    EXPECT_EQ(s.uncertainty.cameras[c].fx_std_px, before.uncertainty.cameras[c].fx_std_px);
  }
  EXPECT_EQ(s.uncertainty.warnings, before.uncertainty.warnings);
}

// cam02's focal length is 1% longer from frame 60 on (7 px, about a hundred of its std): its
// halves disagree, its std are scaled by the ratio, and a warning names it.
TEST(CrossValidation, CameraWhoseFocalLengthChangesIsNamedAndItsStdScaled) {
  std::mt19937 rng(22);
  const Board board = RingBoard();
  const std::vector<Camera> truth = ThreeCameras(&rng);
  std::vector<Camera> zoomed = truth;
  zoomed[2].K(0, 0) *= 1.01;
  zoomed[2].K(1, 1) *= 1.01;
  std::vector<Rigid3d> wfb;
  const TakeDetections first = Observe(board, truth, 60, &rng, &wfb);
  const TakeDetections second = Observe(board, zoomed, 60, &rng, &wfb);
  const TakeDetections det = Concatenate(truth, first, second);
  const RigCalibrationOptions options = StartAtTruth(truth);
  Rig rig;
  RigCalibrationSummary s;
  std::string error;
  ASSERT_TRUE(CalibrateRig(board, det, options, &rig, &s, &error)) << error;
  const CameraUncertainty before = s.uncertainty.cameras[2];
  CrossValidationSummary cv;
  ASSERT_TRUE(CrossValidateRig(board, det, options, rig, CrossValidationOptions(), &s, &cv))
      << cv.message;
  std::printf("%s\n", cv.BriefReport().c_str());
  // The halves split at the middle shared frameset, not at frame 60 (the board is not seen by
  // all three cameras in every frame), so the second half mixes both focal lengths.
  const CameraCrossValidation& r = cv.cameras[2];
  EXPECT_FALSE(r.consistent);
  EXPECT_GT(r.scale, 3.0);
  EXPECT_GT(r.second_fx, r.first_fx);
  const CameraUncertainty& after = s.uncertainty.cameras[2];
  EXPECT_DOUBLE_EQ(after.fx_std_px, r.scale * before.fx_std_px);
  EXPECT_DOUBLE_EQ(after.rotation_std_deg, r.scale * before.rotation_std_deg);
  EXPECT_DOUBLE_EQ(after.projection_std_max_px, r.scale * before.projection_std_max_px);
  bool named = false;
  for (const std::string& w : s.uncertainty.warnings)
    named |= w.rfind("camera " + truth[2].name + ": the two halves of the take disagree", 0) == 0;
  EXPECT_TRUE(named);
}

// A camera that sees the board only in the first third cannot be calibrated from the second half:
// the halves are alternate runs of frames instead. One that sees it in 5 frames cannot be split at
// all: not computed, and the full run's figures stay as they were.
TEST(CrossValidation, FallsBackToAlternateRunsThenGivesUpLeavingTheFigures) {
  std::mt19937 rng(23);
  const Board board = RingBoard();
  const std::vector<Camera> truth = ThreeCameras(&rng);
  std::vector<Rigid3d> wfb;
  TakeDetections det = Observe(board, truth, 60, &rng, &wfb);
  // Camera 1 sees the board only in the take's first third: cameras 0 and 2 still share
  // frames after it, so the middle shared frame lies beyond it and the second half in time has
  // no view of camera 1, whatever the scene.
  const int64_t split = det.num_frames / 3;
  const auto hide_from = [&](TakeDetections* d, int camera, int64_t first) {
    for (int64_t f = first; f < d->num_frames; ++f) {
      d->per_camera[camera][f] = BoardDetection();
      d->per_camera[camera][f].rejected = "board not found";
    }
  };
  hide_from(&det, 1, split);
  const RigCalibrationOptions options = StartAtTruth(truth);
  Rig rig;
  RigCalibrationSummary s;
  std::string error;
  ASSERT_TRUE(CalibrateRig(board, det, options, &rig, &s, &error)) << error;
  CrossValidationSummary cv;
  ASSERT_TRUE(CrossValidateRig(board, det, options, rig, CrossValidationOptions(), &s, &cv))
      << cv.message;
  EXPECT_EQ(cv.split, CrossValidationSplit::kAlternateFrames);
  EXPECT_NE(cv.halves_in_time_message.find("second half alone"), std::string::npos)
      << cv.halves_in_time_message;
  // The longest runs that leave camera 1 views in both halves: shorter than its third.
  EXPECT_GE(cv.block_frames, 1);
  EXPECT_LT(cv.block_frames, split);
  EXPECT_NE(cv.BriefReport().find("alternate runs of " + std::to_string(cv.block_frames)),
            std::string::npos)
      << cv.BriefReport();

  int seen = 0;
  for (int64_t f = 0; f < det.num_frames; ++f) {
    if (det.per_camera[1][f].ok() && ++seen > 5) hide_from(&det, 1, f);
    if (seen > 5) break;
  }
  RigCalibrationOptions few = options;
  few.min_frames_per_camera = 5;
  ASSERT_TRUE(CalibrateRig(board, det, few, &rig, &s, &error)) << error;
  const double fx_std = s.uncertainty.cameras[1].fx_std_px;
  EXPECT_FALSE(CrossValidateRig(board, det, few, rig, CrossValidationOptions(), &s, &cv));
  EXPECT_FALSE(cv.computed);
  EXPECT_NE(cv.message.find("half alone"), std::string::npos) << cv.message;
  EXPECT_EQ(s.uncertainty.cameras[1].fx_std_px, fx_std);
}

// Runs of 3 frames with a view, alternating between the halves: frames without a view are in
// neither and do not count towards a run; together the halves hold every frame with a view once.
TEST(CrossValidation, AlternateRunsSplitTheFramesWithAView) {
  std::mt19937 rng(24);
  const std::vector<Camera> cams = ThreeCameras(&rng);
  TakeDetections det = NoDetections(cams, 20);
  const std::vector<int> viewed = {0, 1, 2, 5, 6, 7, 8, 9, 12, 13, 15, 19};
  for (int f : viewed) {
    det.per_camera[f % 3][f].rejected.clear();
    det.per_camera[f % 3][f].corners_px = {Eigen::Vector2d(1, 1)};
    det.per_camera[f % 3][f].ids = {0};
    ASSERT_TRUE(det.per_camera[f % 3][f].ok()) << "frame " << f;
  }
  const TakeDetections a = DetectionsOfAlternateBlocks(det, 3, 0);
  const TakeDetections b = DetectionsOfAlternateBlocks(det, 3, 1);
  std::vector<int> in_a, in_b;
  for (int f = 0; f < 20; ++f) {
    const int c = f % 3;
    if (a.per_camera[c][f].ok()) in_a.push_back(f);
    if (b.per_camera[c][f].ok()) in_b.push_back(f);
  }
  EXPECT_EQ(in_a, (std::vector<int>{0, 1, 2, 8, 9, 12}));
  EXPECT_EQ(in_b, (std::vector<int>{5, 6, 7, 13, 15, 19}));
  EXPECT_EQ(AlternateBlockSizes(det), (std::vector<int>{3, 1}));
  EXPECT_THROW(DetectionsOfAlternateBlocks(det, 0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
