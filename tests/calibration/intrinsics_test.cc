// CalibrateIntrinsics on one camera of the synthetic calibration ring (tests/support): the
// summary's termination for each outcome, and the fit consistent with the injected noise.

#include "calibration/intrinsics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/support/calibration_ring.h"

namespace mvcap {
namespace {

using IT = IntrinsicsTermination;

TEST(CalibrateIntrinsics, EndsCalibratedOnRingViewsWithTheNoiseAsRms) {
  std::mt19937 rng(7);
  const Board board = RingBoard();
  const std::vector<Camera> truth = RingCameras(&rng);
  std::vector<Rigid3d> wfb;
  const TakeDetections det = Observe(board, truth, 200, &rng, &wfb);
  Camera cam;
  cam.name = truth[0].name;
  IntrinsicsSummary summary;
  EXPECT_EQ(summary.termination, IT::kNotRun);
  std::string error;
  ASSERT_TRUE(CalibrateIntrinsics(board, det.per_camera[0], truth[0].image_width,
                                  truth[0].image_height, IntrinsicsOptions(), &cam, &summary,
                                  &error))
      << error;
  EXPECT_EQ(summary.termination, IT::kCalibrated);
  EXPECT_TRUE(summary.success);
  // A 2-D Gaussian of sigma s per axis has an RMS norm of s * sqrt(2); the fitted parameters
  // take a little of it, and no more than half again is left by a wrong minimum.
  const double kRmsNoisePx = kRingNoisePx * std::sqrt(2.0);
  EXPECT_LT(summary.rms_px, 1.5 * kRmsNoisePx) << summary.BriefReport();
  EXPECT_GT(summary.rms_px, 0.5 * kRmsNoisePx) << summary.BriefReport();
}

TEST(CalibrateIntrinsics, EndsWithTooFewViewsWithoutTheBoard) {
  std::mt19937 rng(7);
  const std::vector<Camera> truth = RingCameras(&rng);
  const TakeDetections det = NoDetections(truth, 10);
  Camera cam;
  cam.name = truth[0].name;
  IntrinsicsSummary summary;
  std::string error;
  EXPECT_FALSE(CalibrateIntrinsics(RingBoard(), det.per_camera[0], truth[0].image_width,
                                   truth[0].image_height, IntrinsicsOptions(), &cam, &summary,
                                   &error));
  EXPECT_EQ(summary.termination, IT::kTooFewViews);
  EXPECT_FALSE(summary.success);
  EXPECT_NE(error.find(cam.name), std::string::npos) << error;
}

}  // namespace
}  // namespace mvcap
