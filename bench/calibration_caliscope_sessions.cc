// calibration/: the caliscope 4-webcam session (../shared/data/calibration/caliscope_charuco_4cam)
// against caliscope's own rig (camera_array.toml), and whether the reported uncertainty covers
// what changes between runs. Sessions: all framesets, and each half of them (two independent
// takes of the same rig). Per session two calibrations, both with the cameras' time offsets
// estimated: self-calibrated (intrinsics from these videos) and with caliscope's intrinsics held
// fixed. The halves split at the middle of the framesets that two or more cameras saw. Prints,
// per camera, the RMS, the relative rotation and baseline against caliscope's rig,
// and the normalised differences |a - b| / sigma:
//   - self-calibrated vs caliscope's intrinsics (sigma: the self-calibrated run's reported std);
//   - first half vs second half (sigma: both halves' reported std combined, the halves being
//     independent data).
// A fair comparison with caliscope's rig, whose bundle adjustment has no time model: the
// framesets where the board stood still (it moved less than --still-px in every camera over
// the largest time offset, 120 ms), where a time offset changes nothing; there caliscope's
// intrinsics are given and the rig solved with and without time offsets.
// Not a Google Benchmark: one measurement on real data.
//
//   calibration_caliscope_sessions DATA_DIR BOARD_YAML DETECTIONS_CACHE [--board-warp]
//       [--rolling-shutter] [--still-px PX] [--fair-only] [--cross-validate]
// --cross-validate: each self-calibrated session is cross-validated (CrossValidateRig: its
// halves calibrated alone; cameras whose halves disagree get their std scaled) before the
// comparisons.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "calibration/board_detector.h"
#include "calibration/cross_validation.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rig_convert.h"
#include "capture/take.h"

namespace mvcap {
namespace {

namespace fs = std::filesystem;

struct Run {
  std::string label;
  Rig rig;
  RigCalibrationSummary summary;
};

bool LoadDetections(const fs::path& data, const Board& board, const std::string& cache,
                    TakeDetections* det, std::string* error) {
  if (fs::exists(cache) && ReadDetections(cache, board, det, error)) return true;
  Take take;
  ReadTakeOptions read_options;
  read_options.verify_frames = false;
  if (!ReadTake((data / "calibration" / "extrinsic").string(), read_options, &take, error) ||
      !DetectBoardInTake(take, board, TakeDetectionOptions(), det, error))
    return false;
  return WriteDetections(cache, board, *det, error);
}

// The board's image speed in camera c at frame f (px/s): the median over the corners it shares
// with the neighbouring detected frames of their displacement over the time between them; -1
// when no neighbour saw the board.
double BoardSpeedPxPerS(const TakeDetections& det, size_t c, int64_t f) {
  const auto& cam = det.per_camera[c];
  const BoardDetection& d = cam[f];
  std::vector<double> speeds;
  for (int64_t n : {f - 1, f + 1}) {
    if (n < 0 || n >= static_cast<int64_t>(cam.size()) || !cam[n].ok()) continue;
    const double dt_s =
        1e-9 * std::abs(static_cast<double>(det.timestamps_ns[c][n] - det.timestamps_ns[c][f]));
    if (!(dt_s > 0)) continue;
    for (size_t i = 0; i < d.ids.size(); ++i)
      for (size_t j = 0; j < cam[n].ids.size(); ++j)
        if (cam[n].ids[j] == d.ids[i])
          speeds.push_back((cam[n].corners_px[j] - d.corners_px[i]).norm() / dt_s);
  }
  if (speeds.empty()) return -1;
  std::nth_element(speeds.begin(), speeds.begin() + speeds.size() / 2, speeds.end());
  return speeds[speeds.size() / 2];
}

// The detections of the framesets where, in every camera that saw it, the board moved at most
// max_px over `interval_s`; *kept counts the framesets seen by two or more cameras that remain.
TakeDetections StillFrames(const TakeDetections& det, double max_px, double interval_s, int* kept) {
  TakeDetections out = det;
  *kept = 0;
  for (int64_t f = 0; f < det.num_frames; ++f) {
    bool still = true;
    int seen = 0;
    for (size_t c = 0; c < det.per_camera.size(); ++c) {
      if (!det.per_camera[c][f].ok()) continue;
      ++seen;
      const double v = BoardSpeedPxPerS(det, c, f);
      if (v < 0 || v * interval_s > max_px) still = false;
    }
    if (still && seen >= 2) {
      ++*kept;
      continue;
    }
    for (auto& cam : out.per_camera) {
      cam[f] = BoardDetection();
      cam[f].rejected = "not processed";
    }
  }
  return out;
}

Rigid3d Relative(const Rig& rig, int c) {
  return rig.cameras[c].cam_from_world * rig.cameras[0].cam_from_world.Inverse();
}

void PrintRun(const Run& r, const Rig& ref) {
  const RigCalibrationSummary& s = r.summary;
  std::printf("%s: %s\n", r.label.c_str(), s.BriefReport().c_str());
  for (size_t c = 0; c < r.rig.cameras.size(); ++c) {
    const CameraUncertainty& u = s.uncertainty.cameras[c];
    std::printf(
        "  %s: RMS %.3f px (systematic %.3f), fx %.1f +- %.1f px (caliscope %.1f), offset %+.1f ms",
        r.rig.cameras[c].name.c_str(), s.cameras[c].rms_px, s.cameras[c].systematic_rms_px,
        r.rig.cameras[c].fx(), u.fx_std_px, ref.cameras[c].fx(), s.cameras[c].time_offset_ms);
    if (c > 0) {
      const Rigid3d mine = Relative(r.rig, static_cast<int>(c)),
                    theirs = Relative(ref, static_cast<int>(c));
      const double b_mine = mine.translation.norm(), b_theirs = theirs.translation.norm();
      std::printf("; vs caliscope: rotation %.3f deg (std %.3f), baseline %+.2f%% (std %.2f%%)",
                  RotationDifferenceDeg(mine, theirs), u.rotation_std_deg,
                  100 * (b_mine / b_theirs - 1), 0.1 * u.centre_std_mm / b_theirs);
    }
    std::printf("\n");
  }
  if (s.rolling_shutter_estimated)
    for (const CameraCalibrationStats& c : s.cameras)
      std::printf("  %s: readout %+.1f +- %.1f ms\n", c.name.c_str(), c.readout_ms,
                  c.readout_std_ms);
  if (s.board_warp_estimated)
    std::printf("  board warp: w_x %.2f +- %.2f mm, w_y %.2f +- %.2f mm\n",
                1e3 * s.board_warp_m.x(), 1e3 * s.board_warp_std_m.x(), 1e3 * s.board_warp_m.y(),
                1e3 * s.board_warp_std_m.y());
  for (const std::string& w : s.uncertainty.warnings) std::printf("  warning: %s\n", w.c_str());
}

// Per camera |a - b| in units of the given sigma for fx, the relative rotation and the baseline;
// sigma_b_weight 0 uses a's std alone, 1 combines both runs' std in quadrature.
double CompareRuns(const Run& a, const Run& b, double sigma_b_weight) {
  std::printf(
      "%s vs %s (sigma: %s):\n", a.label.c_str(), b.label.c_str(),
      sigma_b_weight > 0 ? "both runs' std combined" : std::string("std of " + a.label).c_str());
  double worst = 0;
  const auto combine = [&](double sa, double sb) {
    return std::sqrt(sa * sa + sigma_b_weight * sb * sb);
  };
  for (size_t c = 0; c < a.rig.cameras.size(); ++c) {
    const CameraUncertainty& ua = a.summary.uncertainty.cameras[c];
    const CameraUncertainty& ub = b.summary.uncertainty.cameras[c];
    if (ua.intrinsics_fixed && ub.intrinsics_fixed) {
      std::printf("  %s: intrinsics fixed", a.rig.cameras[c].name.c_str());
    } else {
      const double z_fx = std::abs(a.rig.cameras[c].fx() - b.rig.cameras[c].fx()) /
                          combine(ua.fx_std_px, ub.fx_std_px);
      std::printf("  %s: fx %.1f vs %.1f px: %.2f sigma", a.rig.cameras[c].name.c_str(),
                  a.rig.cameras[c].fx(), b.rig.cameras[c].fx(), z_fx);
      worst = std::max(worst, z_fx);
    }
    if (c > 0) {
      const Rigid3d ra = Relative(a.rig, static_cast<int>(c)),
                    rb = Relative(b.rig, static_cast<int>(c));
      const double drot = RotationDifferenceDeg(ra, rb);
      const double dbase_mm = 1e3 * std::abs(ra.translation.norm() - rb.translation.norm());
      const double z_rot = drot / combine(ua.rotation_std_deg, ub.rotation_std_deg);
      const double z_base = dbase_mm / combine(ua.centre_std_mm, ub.centre_std_mm);
      std::printf("; rotation %.3f deg: %.2f sigma; baseline %.1f mm: %.2f sigma", drot, z_rot,
                  dbase_mm, z_base);
      worst = std::max({worst, z_rot, z_base});
    }
    std::printf("\n");
  }
  std::printf("  worst: %.2f sigma\n", worst);
  return worst;
}

// The largest image displacement of the board over `interval_s` among the cameras that saw
// frameset f (px), or -1 when a camera's speed is unknown.
double FramesetMotionPx(const TakeDetections& det, int64_t f, double interval_s, int* seen) {
  double worst = 0;
  *seen = 0;
  for (size_t c = 0; c < det.per_camera.size(); ++c) {
    if (!det.per_camera[c][f].ok()) continue;
    ++*seen;
    const double v = BoardSpeedPxPerS(det, c, f);
    if (v < 0) return -1;
    worst = std::max(worst, v * interval_s);
  }
  return worst;
}

// Rotation (deg) and baseline (%) of each camera relative to camera 0 in rig a against rig b.
void PrintRigDifference(const char* what, const Rig& a, const Rig& b) {
  std::printf("%s:", what);
  for (size_t c = 1; c < a.cameras.size(); ++c) {
    const Rigid3d ra = Relative(a, static_cast<int>(c)), rb = Relative(b, static_cast<int>(c));
    std::printf(" %s %.3f deg %+.2f%%;", a.cameras[c].name.c_str(), RotationDifferenceDeg(ra, rb),
                100 * (ra.translation.norm() / rb.translation.norm() - 1));
  }
  std::printf("\n");
}

// A fair comparison with caliscope's rig, whose bundle adjustment has no time model. How far the
// board moves over the largest time offset (whether still framesets exist, where an offset
// would not matter); then caliscope's intrinsics given, the rig solved on all framesets without
// time offsets (caliscope's own model) and with them, and on the still framesets when there are
// at least kMinStillFramesets; each against caliscope's rig, and the two models against each
// other (what the time model moves).
bool CompareFairly(const Board& board, const TakeDetections& det, const Rig& ref, double still_px) {
  constexpr double kLargestOffsetS = 0.120;  // cam_1's, from the runs above
  constexpr int kMinStillFramesets = 10;
  std::vector<double> motion;
  for (int64_t f = 0; f < det.num_frames; ++f) {
    int seen = 0;
    const double m = FramesetMotionPx(det, f, kLargestOffsetS, &seen);
    if (seen >= 2 && m >= 0) motion.push_back(m);
  }
  std::sort(motion.begin(), motion.end());
  if (!motion.empty())
    std::printf(
        "board motion over %.0f ms, worst camera per shared frameset (%zu): min %.1f, "
        "quartiles %.1f / %.1f / %.1f, max %.1f px\n",
        1e3 * kLargestOffsetS, motion.size(), motion.front(), motion[motion.size() / 4],
        motion[motion.size() / 2], motion[3 * motion.size() / 4], motion.back());
  int kept = 0;
  const TakeDetections still = StillFrames(det, still_px, kLargestOffsetS, &kept);
  std::printf("still framesets (board moves <= %.2f px in %.0f ms): %d\n", still_px,
              1e3 * kLargestOffsetS, kept);
  std::vector<std::pair<std::string, const TakeDetections*>> sessions = {{"all", &det}};
  if (kept >= kMinStillFramesets) sessions.push_back({"still", &still});
  for (const auto& [name, d] : sessions) {
    Run runs[2];
    for (int offsets = 0; offsets < 2; ++offsets) {
      RigCalibrationOptions options;
      options.estimate_time_offsets = offsets == 1;
      options.initial_intrinsics = ref;
      options.refine_intrinsics = false;
      runs[offsets].label =
          name + ", caliscope intrinsics, " + (offsets ? "time offsets" : "no time offsets");
      std::string error;
      if (!CalibrateRig(board, *d, options, &runs[offsets].rig, &runs[offsets].summary, &error)) {
        std::fprintf(stderr, "mvcap: error: %s: %s\n", runs[offsets].label.c_str(), error.c_str());
        return false;
      }
      PrintRun(runs[offsets], ref);
    }
    PrintRigDifference((name + ": time offsets vs none (what the time model moves)").c_str(),
                       runs[1].rig, runs[0].rig);
    PrintRigDifference((name + ": no time offsets vs caliscope (same model)").c_str(), runs[0].rig,
                       ref);
    PrintRigDifference((name + ": time offsets vs caliscope").c_str(), runs[1].rig, ref);
  }
  return true;
}

int Main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  if (argc < 4) {
    std::fprintf(
        stderr,
        "usage: %s DATA_DIR BOARD_YAML DETECTIONS_CACHE [--board-warp] [--rolling-shutter]\n",
        argv[0]);
    return 2;
  }
  const fs::path data = argv[1];
  bool board_warp = false, rolling_shutter = false;
  double still_px = 1.0;
  bool fair_only = false, cross_validate = false;
  for (int i = 4; i < argc; ++i) {
    board_warp |= std::strcmp(argv[i], "--board-warp") == 0;
    rolling_shutter |= std::strcmp(argv[i], "--rolling-shutter") == 0;
    if (std::strcmp(argv[i], "--still-px") == 0 && i + 1 < argc) still_px = std::atof(argv[++i]);
    fair_only |= std::strcmp(argv[i], "--fair-only") == 0;
    cross_validate |= std::strcmp(argv[i], "--cross-validate") == 0;
  }
  std::string error;
  Board board;
  Rig ref;
  TakeDetections det;
  if (!ReadBoard(argv[2], &board, &error) ||
      !ReadRigAs((data / "camera_array.toml").string(), RigFormat::kCameraArrayToml, {}, &ref,
                 &error) ||
      !LoadDetections(data, board, argv[3], &det, &error)) {
    std::fprintf(stderr, "mvcap: error: %s\n", error.c_str());
    return 1;
  }
  if (fair_only) return CompareFairly(board, det, ref, still_px) ? 0 : 1;
  const int64_t half = MiddleSharedFrame(det);
  const std::vector<std::pair<std::string, TakeDetections>> sessions = {
      {"all", det},
      {"first half", DetectionsInFrames(det, 0, half)},
      {"second half", DetectionsInFrames(det, half, det.num_frames)}};
  std::printf("halves: frames 0..%lld and %lld..%lld\n", static_cast<long long>(half - 1),
              static_cast<long long>(half), static_cast<long long>(det.num_frames - 1));
  std::vector<Run> self, given;
  for (const auto& [name, d] : sessions) {
    RigCalibrationOptions options;
    options.estimate_time_offsets = true;
    options.estimate_board_warp = board_warp;
    options.estimate_rolling_shutter = rolling_shutter;
    Run s{name + ", self-calibrated", {}, {}};
    if (!CalibrateRig(board, d, options, &s.rig, &s.summary, &error)) {
      std::fprintf(stderr, "mvcap: error: %s: %s\n", s.label.c_str(), error.c_str());
      return 1;
    }
    if (cross_validate) {
      CrossValidationSummary cv;
      if (!CrossValidateRig(board, d, options, s.rig, CrossValidationOptions(), &s.summary, &cv))
        std::printf("%s: cross-validation not computed: %s\n", s.label.c_str(), cv.message.c_str());
      else
        std::printf("%s: %s\n", s.label.c_str(), cv.BriefReport().c_str());
    }
    PrintRun(s, ref);
    options.initial_intrinsics = ref;
    options.refine_intrinsics = false;
    Run g{name + ", caliscope intrinsics", {}, {}};
    if (!CalibrateRig(board, d, options, &g.rig, &g.summary, &error)) {
      std::fprintf(stderr, "mvcap: error: %s: %s\n", g.label.c_str(), error.c_str());
      return 1;
    }
    PrintRun(g, ref);
    self.push_back(std::move(s));
    given.push_back(std::move(g));
  }
  for (size_t i = 0; i < sessions.size(); ++i) CompareRuns(self[i], given[i], 0.0);
  CompareRuns(self[1], self[2], 1.0);
  CompareRuns(given[1], given[2], 1.0);
  return CompareFairly(board, det, ref, still_px) ? 0 : 1;
}

}  // namespace
}  // namespace mvcap

int main(int argc, char** argv) { return mvcap::Main(argc, argv); }
