// Intrinsics and a stereo pair on OpenCV's classic stereo chessboard photos
// (../shared/data/calibration/opencv_stereo; reference: left_intrinsics.yml).

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "calibration/intrinsics.h"
#include "calibration/rig_calibrator.h"

namespace mvcap {
namespace {

const std::string kDir = std::string(MVCAP_SHARED_DATA_DIR) + "/calibration/opencv_stereo";

Board StereoBoard() {
  Board b;
  b.type = "chessboard";
  b.inner_corners_x = 9;
  b.inner_corners_y = 6;
  b.square_size = 0.025;
  return b;
}

std::vector<BoardDetection> Detect(const std::string& side, const BoardDetectorOptions& options,
                                   std::vector<int>* numbers = nullptr) {
  std::vector<BoardDetection> out;
  for (int i = 1; i <= 14; ++i) {
    if (i == 10) continue;
    char name[32];
    std::snprintf(name, sizeof(name), "/%s%02d.jpg", side.c_str(), i);
    const cv::Mat img = cv::imread(kDir + name, cv::IMREAD_COLOR);  // as OpenCV's sample
    if (img.empty()) continue;
    out.push_back(DetectBoard(StereoBoard(), img, options));
    if (numbers) numbers->push_back(i);
  }
  return out;
}

TEST(IntrinsicsReal, OpenCvStereoLeftMatchesPublishedCalibration) {
  if (!std::filesystem::exists(kDir)) GTEST_SKIP() << "no shared data at " << kDir;
  // OpenCV's calibration sample: findChessboardCorners + cornerSubPix 11x11, fixed aspect ratio.
  BoardDetectorOptions det;
  det.chessboard_method = "classic";
  det.min_sharpness = 0;
  const std::vector<BoardDetection> views = Detect("left", det);
  IntrinsicsOptions options;
  options.fix_aspect_ratio = true;
  options.max_frames = 0;
  Camera cam;
  cam.name = "left";
  IntrinsicsSummary summary;
  std::string error;
  ASSERT_TRUE(CalibrateIntrinsics(StereoBoard(), views, 640, 480, options, &cam, &summary, &error))
      << error;
  std::printf("left: %s fx %.3f fy %.3f cx %.3f cy %.3f\n", summary.BriefReport().c_str(), cam.fx(),
              cam.fy(), cam.cx(), cam.cy());
  EXPECT_EQ(summary.frames_used, 13);
  const double kFx = 535.916, kRms = 0.3926;
  EXPECT_NEAR(cam.fx() / kFx, 1.0, 0.005);
  EXPECT_NEAR(cam.fy(), cam.fx(), 1e-9);
  EXPECT_NEAR(summary.rms_px, kRms, 0.02);
  // The accurate detector gives the same camera, with a lower RMS.
  const std::vector<BoardDetection> sb = Detect("left", BoardDetectorOptions());
  Camera cam_sb;
  cam_sb.name = "left";
  IntrinsicsSummary summary_sb;
  ASSERT_TRUE(
      CalibrateIntrinsics(StereoBoard(), sb, 640, 480, options, &cam_sb, &summary_sb, &error))
      << error;
  std::printf("left (findChessboardCornersSB): %s fx %.3f\n", summary_sb.BriefReport().c_str(),
              cam_sb.fx());
  EXPECT_NEAR(cam_sb.fx() / kFx, 1.0, 0.01);
}

TEST(IntrinsicsReal, OpenCvStereoPairHasSensibleBaseline) {
  if (!std::filesystem::exists(kDir)) GTEST_SKIP() << "no shared data at " << kDir;
  BoardDetectorOptions det;
  det.min_sharpness = 0;
  std::vector<int> numbers;
  TakeDetections take;
  take.camera_names = {"left", "right"};
  take.image_widths = {640, 640};
  take.image_heights = {480, 480};
  take.per_camera.push_back(Detect("left", det, &numbers));
  take.per_camera.push_back(Detect("right", det));
  take.num_frames = static_cast<int64_t>(numbers.size());
  ASSERT_EQ(take.per_camera[1].size(), take.per_camera[0].size());
  RigCalibrationOptions options;
  options.intrinsics.fix_aspect_ratio = true;
  Rig rig;
  RigCalibrationSummary summary;
  std::string error;
  ASSERT_TRUE(CalibrateRig(StereoBoard(), take, options, &rig, &summary, &error)) << error;
  std::printf("%s\n", summary.BriefReport().c_str());
  const Rigid3d right_from_left =
      rig.cameras[1].cam_from_world * rig.cameras[0].cam_from_world.Inverse();
  const double baseline = right_from_left.translation.norm();
  std::printf("stereo baseline %.4f m, t = (%.4f, %.4f, %.4f), rotation %.3f deg\n", baseline,
              right_from_left.translation.x(), right_from_left.translation.y(),
              right_from_left.translation.z(), RotationDifferenceDeg(right_from_left, Rigid3d()));
  // A side-by-side pair: the baseline is mostly along x (right camera at +x of the left one,
  // so t_x < 0), a few centimetres to a decimetre, and nearly parallel optical axes.
  EXPECT_GT(baseline, 0.05);
  EXPECT_LT(baseline, 0.15);
  EXPECT_LT(right_from_left.translation.x(), -0.9 * baseline);
  EXPECT_LT(RotationDifferenceDeg(right_from_left, Rigid3d()), 5.0);
  EXPECT_LT(summary.rms_px, 0.5);
}

}  // namespace
}  // namespace mvcap
