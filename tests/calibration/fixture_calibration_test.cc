// Rig calibration on the rendered synthetic calibration fixture (testdata/calibration) against
// its ground truth (testdata/rig.yaml, testdata/calibration_gt/board_poses.json): detection error
// on the renders, and the accuracy targets (focal length within 0.2%, principal point 1 px,
// centres 3 mm, rotations 0.05 deg).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "calibration/board_detector.h"
#include "calibration/intrinsics.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rig_comparison.h"
#include "capture/take.h"
#include "tests/support/sequenced_draws.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;
// MVCAP_FIXTURE_DIR points the test at another generation of the fixtures (studio experiments).
const fs::path kFixtures =
    std::getenv("MVCAP_FIXTURE_DIR") ? std::getenv("MVCAP_FIXTURE_DIR") : MVCAP_TESTDATA_DIR;

// The calibration accuracy targets on the synthetic fixture.
constexpr double kMaxFocalErrorPercent = 0.2;
constexpr double kMaxPrincipalPointErrorPx = 1.0;
constexpr double kMaxCentreErrorMm = 3.0;
constexpr double kMaxRotationErrorDeg = 0.05;

struct Fixture {
  Board board;
  Rig truth;
  std::map<int, Rigid3d> world_from_board;  // frame -> pose
  TakeDetections detections;
};

// Reads the fixture and detects the board once per test binary.
const Fixture& LoadFixture() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    std::string error;
    EXPECT_TRUE(ReadBoard((kFixtures / "board.yaml").string(), &f->board, &error)) << error;
    EXPECT_TRUE(ReadRig((kFixtures / "rig.yaml").string(), &f->truth, &error)) << error;
    std::ifstream in(kFixtures / "calibration_gt" / "board_poses.json");
    const nlohmann::json gt = nlohmann::json::parse(in);
    for (const auto& fr : gt.at("frames")) {
      const auto q = fr.at("q_wxyz").get<std::vector<double>>();
      const auto t = fr.at("t").get<std::vector<double>>();
      f->world_from_board[fr.at("frame").get<int>()] =
          Rigid3d(Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized(),
                  Eigen::Vector3d(t[0], t[1], t[2]));
    }
    Take take;
    EXPECT_TRUE(ReadTake((kFixtures / "calibration").string(), ReadTakeOptions(), &take, &error))
        << error;
    EXPECT_TRUE(DetectBoardInTake(take, f->board, TakeDetectionOptions(), &f->detections, &error))
        << error;
    return f;
  }();
  return *fixture;
}

// The true pixel of corner `id` of the board at `frame` in camera c.
Eigen::Vector2d TruePixel(const Fixture& fx, int c, int frame, int id) {
  const Eigen::MatrixX3d corners = fx.board.CornersInBoard();
  const Eigen::Vector3d x =
      fx.world_from_board.at(frame) * Eigen::Vector3d(corners.row(id).transpose());
  const Camera& cam = fx.truth.cameras[fx.truth.Find(fx.detections.camera_names[c])];
  return *cam.Project(x);
}

// The fixture's accepted detections with their corners replaced by the projected truth (plus
// seeded Gaussian noise of sigma_px per axis): same cameras, frames and corner ids.
TakeDetections TrueCorners(const Fixture& fx, double sigma_px, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma_px > 0 ? sigma_px : 1);
  TakeDetections out = fx.detections;
  for (size_t c = 0; c < out.per_camera.size(); ++c)
    for (size_t f = 0; f < out.per_camera[c].size(); ++f) {
      BoardDetection& d = out.per_camera[c][f];
      if (!d.ok()) continue;
      for (size_t k = 0; k < d.ids.size(); ++k) {
        d.corners_px[k] = TruePixel(fx, static_cast<int>(c), static_cast<int>(f), d.ids[k]);
        if (sigma_px > 0) d.corners_px[k] += DrawVector<2>([&] { return noise(rng); });
      }
    }
  return out;
}

struct DetectionError {
  double rms_px = 0, median_px = 0, max_px = 0;
  double above_half_px = 0;  // fraction of corners more than 0.5 px off
  Eigen::Vector2d mean_px = Eigen::Vector2d::Zero();
  int corners = 0;
};

// Error of the accepted detections against the projected truth, camera -1 = all; corners off by
// more than max_px are left out.
DetectionError MeasureDetectionError(const Fixture& fx, int camera, double max_px = 1e9) {
  std::vector<double> e;
  DetectionError out;
  for (size_t c = 0; c < fx.detections.per_camera.size(); ++c) {
    if (camera >= 0 && static_cast<int>(c) != camera) continue;
    for (size_t f = 0; f < fx.detections.per_camera[c].size(); ++f) {
      const BoardDetection& d = fx.detections.per_camera[c][f];
      if (!d.ok()) continue;
      for (size_t k = 0; k < d.ids.size(); ++k) {
        const Eigen::Vector2d r =
            d.corners_px[k] - TruePixel(fx, static_cast<int>(c), static_cast<int>(f), d.ids[k]);
        if (r.norm() > max_px) continue;
        e.push_back(r.norm());
        out.mean_px += r;
      }
    }
  }
  out.corners = static_cast<int>(e.size());
  if (e.empty()) return out;
  out.mean_px /= e.size();
  double sq = 0;
  for (double v : e) sq += v * v;
  out.rms_px = std::sqrt(sq / e.size());
  std::sort(e.begin(), e.end());
  out.median_px = e[e.size() / 2];
  out.max_px = e.back();
  out.above_half_px =
      static_cast<double>(e.end() - std::upper_bound(e.begin(), e.end(), 0.5)) / e.size();
  return out;
}

RigComparison Calibrate(const Fixture& fx, const TakeDetections& det, const char* label,
                        RigCalibrationSummary* summary,
                        const RigCalibrationOptions& options = RigCalibrationOptions()) {
  Rig rig;
  std::string error;
  const bool ok = CalibrateRig(fx.board, det, options, &rig, summary, &error);
  EXPECT_TRUE(ok) << label << ": " << error << " / " << summary->TerminationText();
  if (!summary->success) return RigComparison();
  const RigComparison cmp = CompareRigs(fx.truth, rig);
  std::printf("[%s] RMS %.3f px; %s\n%s\n", label, summary->rms_px, cmp.BriefReport().c_str(),
              summary->BriefReport().c_str());
  for (const CameraCalibrationStats& c : summary->cameras)
    std::printf(
        "  %s: intrinsics RMS %.3f px, BA RMS %.3f px, %d frames, %d corners, %d outliers, "
        "coverage %.0f%%\n",
        c.name.c_str(), c.intrinsics_rms_px, c.rms_px, c.frames_used, c.observations, c.outliers,
        100 * c.coverage);
  for (const CameraComparison& c : cmp.cameras)
    std::printf("  %s focal %.3f%% pp %.2f px centre %.2f mm rot %.3f deg\n", c.name.c_str(),
                c.focal_error_percent, c.principal_point_error_px, c.centre_error_mm,
                c.rotation_error_deg);
  return cmp;
}

TEST(FixtureCalibration, DetectionErrorOnRendersIsSubpixel) {
  const Fixture& fx = LoadFixture();
  ASSERT_FALSE(fx.detections.per_camera.empty());
  for (size_t c = 0; c < fx.detections.per_camera.size(); ++c) {
    std::vector<BoardDetection> ok;
    for (const BoardDetection& d : fx.detections.per_camera[c])
      if (d.ok()) ok.push_back(d);
    const DetectionError e = MeasureDetectionError(fx, static_cast<int>(c));
    std::printf(
        "%s: %zu frames, %d corners, coverage %.0f%%; error RMS %.3f median %.3f max %.3f "
        "px, mean (%.3f, %.3f) px\n",
        fx.detections.camera_names[c].c_str(), ok.size(), e.corners,
        100 * ImageCoverage(ok, fx.detections.image_widths[c], fx.detections.image_heights[c]),
        e.rms_px, e.median_px, e.max_px, e.mean_px.x(), e.mean_px.y());
    // Every camera sees enough of the double-sided board to calibrate on its own.
    EXPECT_GE(ok.size(), 10u) << fx.detections.camera_names[c];
    // No bias: the mean error is far below the median (measured |mean| <= 0.03 px).
    EXPECT_LT(e.mean_px.norm(), 0.05) << fx.detections.camera_names[c];
  }
  const DetectionError all = MeasureDetectionError(fx, -1);
  std::printf("all: %d corners, RMS %.3f px, median %.3f px, max %.3f px, %.1f%% above 0.5 px\n",
              all.corners, all.rms_px, all.median_px, all.max_px, 100 * all.above_half_px);
  // Target: cornerSubPix brings the median error to about 0.1 px on rendered boards (measured
  // 0.070 px on the grey MJPEG at quality 90 with the gap-wide window, 0.075 px with a window of
  // 0.1 square; 0.069 px on OpenCV's colour MJPEG with the narrower one); the tail above
  // 0.5 px (measured 1.0%) is what the bundle adjustment drops.
  EXPECT_LT(all.median_px, 0.1);
  EXPECT_LT(all.above_half_px, 0.02);
}

// The pipeline has no modelling error: on the true projections of exactly the detected corners
// it returns the true rig (up to the solver's tolerances).
TEST(FixtureCalibration, ExactCornersGiveTheTrueRig) {
  const Fixture& fx = LoadFixture();
  RigCalibrationSummary s;
  const RigComparison cmp = Calibrate(fx, TrueCorners(fx, 0.0, 1), "exact projected corners", &s);
  ASSERT_TRUE(s.success);
  EXPECT_LT(s.rms_px, 1e-3);
  EXPECT_TRUE(cmp.Within(1e-3, 1e-2, 1e-2, 1e-3)) << cmp.BriefReport();
}

// The calibration accuracy targets on the real detections of the rendered fixture.
TEST(FixtureCalibration, MeetsTheCalibrationTargetsOnRenderedFixture) {
  const Fixture& fx = LoadFixture();
  RigCalibrationSummary s;
  const RigComparison cmp = Calibrate(fx, fx.detections, "detections", &s);
  ASSERT_TRUE(s.success);
  EXPECT_LT(cmp.max_focal_error_percent, kMaxFocalErrorPercent);
  EXPECT_LT(cmp.max_principal_point_error_px, kMaxPrincipalPointErrorPx);
  EXPECT_LT(cmp.max_centre_error_mm, kMaxCentreErrorMm);
  EXPECT_NEAR(cmp.scale_to_truth, 1.0, 1e-3);
  // Each camera's rotation error follows its principal point error over the focal length (at
  // 480x360, 1 px is 0.15 deg). The wave through the ring alone left 0.79 px and 0.117 deg; 80
  // frames with 6 tilted close-ups per camera 0.55 px and 0.069 deg (colour MJPEG .avi). Grey
  // MJPEG (quality 90) fits 120 frames (63 waved, 7 close-ups per camera) in the 30 MiB budget:
  // measured 0.32 px and 0.040 deg on this fixture (0.045 deg with a cornerSubPix window of 0.1
  // square instead of the whole marker gap). Met on this noise draw; the same path with the
  // sensor noise seeded 1 or 2 (FixtureOptions::seed) measured 0.057 and 0.033 deg (0.066 and
  // 0.048 with the narrower window), so another draw can miss it.
  EXPECT_LT(cmp.max_rotation_error_deg, kMaxRotationErrorDeg);
  // Final RMS consistent with the detection noise: the RMS of the inlier detection errors
  // (those under the 0.5 px outlier threshold), within 25% (the fit absorbs a few degrees of
  // freedom per view, and board poses absorb part of the error).
  const DetectionError e = MeasureDetectionError(fx, -1, 0.5);
  std::printf("final RMS %.3f px, inlier detection error RMS %.3f px\n", s.rms_px, e.rms_px);
  EXPECT_NEAR(s.rms_px, e.rms_px, 0.25 * e.rms_px);
}

}  // namespace
}  // namespace mvcap
