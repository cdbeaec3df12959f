// The real 4-camera ChArUco calibration videos of caliscope
// (../shared/data/calibration/caliscope_charuco_4cam; reference: its camera_array.toml).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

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
    std::printf(
        "  %s from %s: rotation differs by %.3f deg, baseline %.4f m vs caliscope %.4f m "
        "(%+.2f%%), direction %.2f deg apart; fx %.1f vs %.1f\n",
        rig.cameras[c].name.c_str(), rig.cameras[0].name.c_str(), drot, b_mine, b_theirs,
        100 * (b_mine / b_theirs - 1),
        std::acos(std::clamp(mine.translation.normalized().dot(theirs.translation.normalized()),
                             -1.0, 1.0)) *
            180 / M_PI,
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
  // Target: every camera's RMS at most 0.6 px (the per-camera intrinsic RMS, the figure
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

  // (a') The same with the cameras' time offsets estimated. These webcams are not synchronised:
  // without the model the moving board leaves 0.62-1.19 px (measured); with it every camera's
  // bundle-adjustment RMS meets the 0.6 px target (measured 0.40-0.55 px).
  options.estimate_time_offsets = true;
  ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), det, options, &rig, &summary, &error)) << error;
  std::printf("self-calibrated, time offsets estimated: %s\n", summary.BriefReport().c_str());
  for (const CameraCalibrationStats& c : summary.cameras) EXPECT_LE(c.rms_px, kMaxRmsPx) << c.name;
  CompareWithCaliscope(rig, 20.0, 0.15);
  options.estimate_time_offsets = false;

  // (b) Caliscope's intrinsics held fixed: the extrinsics alone.
  ASSERT_TRUE(ReadRigAs(kDir + "/camera_array.toml", RigFormat::kCameraArrayToml, {},
                        &options.initial_intrinsics, &error))
      << error;
  options.refine_intrinsics = false;
  ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), det, options, &rig, &summary, &error)) << error;
  std::printf("caliscope intrinsics fixed: %s\n", summary.BriefReport().c_str());
  // With the same intrinsics two calibrations of the same rig agree closely.
  CompareWithCaliscope(rig, 1.5, 0.03);

  // (b') And with the time offsets estimated (measured 0.41-0.50 px).
  options.estimate_time_offsets = true;
  ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), det, options, &rig, &summary, &error)) << error;
  std::printf("caliscope intrinsics fixed, time offsets estimated: %s\n",
              summary.BriefReport().c_str());
  for (const CameraCalibrationStats& c : summary.cameras) EXPECT_LE(c.rms_px, kMaxRmsPx) << c.name;
  // The offsets do not depend on whose intrinsics are used: cam_1 runs ~120 ms early against its
  // timestamps, cam_2 and cam_3 ~27 ms late (measured -120.5/+25.7/+27.3 and, self-calibrated,
  // -119.5/+30.3/+28.2 ms).
  EXPECT_NEAR(summary.cameras[1].time_offset_ms, -120, 10);
  CompareWithCaliscope(rig, 1.5, 0.03);
}

// Per synchronised frame, the spread of the four cameras' capture times (timestamps.csv:
// sync_index,cam_id,frame_index,frame_time in seconds; video frame k is the k-th sync_index).
std::vector<double> FrameTimeSpreadS() {
  std::ifstream in(kDir + "/calibration/extrinsic/timestamps.csv");
  std::string line;
  std::getline(in, line);
  std::map<int, std::pair<double, double>> range;  // sync_index -> (min, max) time
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string sync, cam, frame, time;
    std::getline(ss, sync, ',');
    std::getline(ss, cam, ',');
    std::getline(ss, frame, ',');
    std::getline(ss, time);
    const double t = std::stod(time);
    auto it = range.find(std::stoi(sync));
    if (it == range.end())
      range[std::stoi(sync)] = {t, t};
    else
      it->second = {std::min(it->second.first, t), std::max(it->second.second, t)};
  }
  std::vector<double> spread;
  for (const auto& [sync, r] : range) spread.push_back(r.second - r.first);
  return spread;
}

// Diagnosis of the bundle-adjusted RMS without the time-offset model (0.66-1.36 px with
// caliscope's intrinsics fixed, against single-camera intrinsics of 0.13-0.41 px). The logged
// capture times of one frame spread by 3 ms at the median, up to 43 ms; dropping the frames
// spread by more than 8 or 4 ms changes the worst camera's RMS by under 10% (1.36 -> 1.26 /
// 1.30 px), so the LOGGED desynchronisation is not the cause. The cause is a constant offset
// between each camera's timestamps and its real capture time (cam_1 ~120 ms), which the logs do
// not show: views of a still board fit (keeping views whose board moved at most 10 px from the
// neighbouring frames: 0.41-0.66 px), and estimate_time_offsets removes it (see above). This
// test keeps the first finding (it fails if the RMS ever does follow the logged spread).
TEST(CharucoReal, BundleRmsDoesNotFollowTheCaptureTimeSpread) {
  if (!std::filesystem::exists(kDir)) GTEST_SKIP() << "no shared data at " << kDir;
  TakeDetections det;
  std::string error;
  ASSERT_TRUE(DetectCaliscope(&det, &error)) << error;
  const std::vector<double> spread = FrameTimeSpreadS();
  ASSERT_EQ(static_cast<int64_t>(spread.size()), det.num_frames);
  RigCalibrationOptions options;
  ASSERT_TRUE(ReadRigAs(kDir + "/camera_array.toml", RigFormat::kCameraArrayToml, {},
                        &options.initial_intrinsics, &error))
      << error;
  options.refine_intrinsics = false;
  std::vector<double> worst;
  for (double max_spread_ms : {1e9, 8.0, 4.0}) {
    TakeDetections kept = det;
    int dropped = 0;
    for (auto& cam : kept.per_camera)
      for (size_t f = 0; f < cam.size(); ++f)
        if (1000 * spread[f] > max_spread_ms && cam[f].ok()) {
          cam[f].rejected = "capture times spread";
          ++dropped;
        }
    Rig rig;
    RigCalibrationSummary summary;
    ASSERT_TRUE(CalibrateRig(CaliscopeBoard(), kept, options, &rig, &summary, &error)) << error;
    double w = 0;
    std::printf("frames with spread <= %.0f ms (%d views dropped):", max_spread_ms, dropped);
    for (const CameraCalibrationStats& c : summary.cameras) {
      std::printf(" %s %.3f px (%d views)", c.name.c_str(), c.rms_px, c.frames_used);
      w = std::max(w, c.rms_px);
    }
    std::printf("\n");
    worst.push_back(w);
  }
  // Within 15% with a third of the views gone.
  EXPECT_GT(worst.back(), 0.85 * worst.front());
  EXPECT_GT(worst[1], 0.85 * worst.front());
}

}  // namespace
}  // namespace mvcap
