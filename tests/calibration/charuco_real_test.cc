// The real 4-camera ChArUco calibration videos of caliscope
// (../shared/data/calibration/caliscope_charuco_4cam; reference: its camera_array.toml).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "calibration/board_detector.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rig_convert.h"
#include "capture/take.h"

namespace mvcap {
namespace {

const std::string kDir = std::string(MVCAP_SHARED_DATA_DIR) + "/calibration/caliscope_charuco_4cam";

Board CaliscopeBoard() {
  Board b;
  b.type = "charuco";
  b.squares_x = 4;
  b.squares_y = 5;
  b.square_size = 0.054;
  b.marker_size = 0.75 * 0.054;
  b.dictionary = "DICT_4X4_1000";
  b.inverted = true;
  return b;
}

bool DetectCaliscope(TakeDetections* det, std::string* error) {
  Take take;
  ReadTakeOptions read_options;
  read_options.verify_frames = false;
  if (!ReadTake(kDir + "/calibration/extrinsic", read_options, &take, error)) return false;
  return DetectBoardInTake(take, CaliscopeBoard(), TakeDetectionOptions(), det, error);
}

// Relative poses of cameras 1..3 from camera 0 against caliscope's camera_array.toml.
void CompareWithCaliscope(const Rig& rig, double max_rotation_deg, double max_baseline_rel) {
  Rig ref;
  std::string error;
  ASSERT_TRUE(ReadRigAs(kDir + "/camera_array.toml", RigFormat::kCameraArrayToml, {}, &ref, &error))
      << error;
  ASSERT_EQ(ref.cameras.size(), 4u);
  for (int c = 1; c < 4; ++c) {
    const Rigid3d mine = rig.cameras[c].cam_from_world * rig.cameras[0].cam_from_world.Inverse();
    const Rigid3d theirs = ref.cameras[c].cam_from_world * ref.cameras[0].cam_from_world.Inverse();
    const double drot = RotationDifferenceDeg(mine, theirs);
    const double b_mine = mine.translation.norm(), b_theirs = theirs.translation.norm();
    std::printf("  %s from %s: rotation differs by %.3f deg, baseline %.4f m vs caliscope %.4f m "
                "(%+.2f%%), direction %.2f deg apart; fx %.1f vs %.1f\n",
                rig.cameras[c].name.c_str(), rig.cameras[0].name.c_str(), drot, b_mine, b_theirs,
                100 * (b_mine / b_theirs - 1),
                std::acos(std::clamp(mine.translation.normalized().dot(theirs.translation.normalized()), -1.0, 1.0)) * 180 / M_PI,
                rig.cameras[c].fx(), ref.cameras[c].fx());
    EXPECT_LT(drot, max_rotation_deg) << rig.cameras[c].name;
    EXPECT_NEAR(b_mine / b_theirs, 1.0, max_baseline_rel) << rig.cameras[c].name;
  }
}

TEST(CharucoReal, CaliscopeFourCamerasCalibrate) {
  if (!std::filesystem::exists(kDir)) GTEST_SKIP() << "no shared data at " << kDir;
  TakeDetections det;
  std::string error;
  ASSERT_TRUE(DetectCaliscope(&det, &error)) << error;
  ASSERT_EQ(det.camera_names.size(), 4u);
  for (size_t c = 0; c < det.camera_names.size(); ++c)
    std::printf("%s: %d of %lld frames accepted\n", det.camera_names[c].c_str(), det.NumAccepted(c),
                static_cast<long long>(det.num_frames));
  // (a) Everything from these videos alone (intrinsics from calibrateCamera on them).
  RigCalibrationOptions options;
  Rig rig;
  RigCalibrationSummary summary;
  ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), det, options, &rig, &summary, &error)) << error;
  std::printf("self-calibrated: %s\n", summary.BriefReport().c_str());
  // Issue 3: every camera's RMS at most 0.6 px (the per-camera intrinsic RMS, the figure
  // caliscope reports: 0.541/0.401/0.366/0.329 px).
  const double kMaxRmsPx = 0.6;
  for (const CameraCalibrationStats& c : summary.cameras) {
    std::printf("  %s: intrinsics RMS %.3f px, bundle adjustment RMS %.3f px\n", c.name.c_str(),
                c.intrinsics_rms_px, c.rms_px);
    EXPECT_LE(c.intrinsics_rms_px, kMaxRmsPx) << c.name;
  }
  // These extrinsic videos alone constrain the intrinsics poorly (the board covers ~12-30% of
  // the image), so the self-calibrated poses are only loosely comparable.
  CompareWithCaliscope(rig, 20.0, 0.15);

  // (b) Caliscope's intrinsics held fixed: the extrinsics alone.
  ASSERT_TRUE(ReadRigAs(kDir + "/camera_array.toml", RigFormat::kCameraArrayToml, {},
                        &options.initial_intrinsics, &error)) << error;
  options.refine_intrinsics = false;
  ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), det, options, &rig, &summary, &error)) << error;
  std::printf("caliscope intrinsics fixed: %s\n", summary.BriefReport().c_str());
  // With the same intrinsics two calibrations of the same rig agree closely.
  CompareWithCaliscope(rig, 1.5, 0.03);
}

}  // namespace
}  // namespace mvcap
