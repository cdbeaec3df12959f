// `mvcap calibrate --take DIR --board board.yaml --out rig.yaml [--report report.json]
//  [--floor-frame N] ...`: detects the board in a calibration take and calibrates the rig.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <limits>

#include "apps/cli_util.h"
#include "apps/commands.h"
#include "apps/outputs.h"
#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/calibration_report.h"
#include "calibration/cross_validation.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rig_convert.h"
#include "capture/take.h"

namespace mvcap {
namespace {

struct CalibrateArgs {
  std::string take, board, out, report, pictures, detections, intrinsics, intrinsics_take,
      initial_rig;
  bool intrinsics_prior = false, board_warp = false, cross_validate = false;
  int floor_frame = -1;
  int num_dist = 5;
  bool fix_principal_point = false, fix_aspect_ratio = false, zero_tangential = false;
  bool fix_intrinsics = false, redetect = false, time_offsets = false, rolling_shutter = false;
  int frame_step = 1;
  int threads = 2;
  int max_frames = 40;
  double loss_scale_px = 1.0;
};

// Detections for a take: from the cache when it matches the take's cameras and frames.
bool LoadOrDetect(const CalibrateArgs& a, const std::string& cache, const Take& take,
                  const Board& board, TakeDetections* det, std::string* error) {
  if (!a.redetect && std::filesystem::exists(cache)) {
    std::string why;
    if (ReadDetections(cache, board, det, &why)) {
      bool same =
          det->num_frames == take.frame_count && det->camera_names.size() == take.cameras.size();
      for (size_t c = 0; same && c < take.cameras.size(); ++c)
        same = det->camera_names[c] == take.cameras[c].name &&
               det->image_widths[c] == take.cameras[c].width &&
               det->image_heights[c] == take.cameras[c].height;
      if (same) {
        spdlog::info("using cached detections {}", cache);
        // The take's timestamps are authoritative (older caches carry none).
        det->timestamps_ns = TakeTimestampsNs(take);
        return true;
      }
      spdlog::info("{}: made for another take; detecting again", cache);
    } else {
      spdlog::info("{}; detecting again", why);
    }
  }
  TakeDetectionOptions options;
  options.frame_step = a.frame_step;
  options.num_threads = a.threads;
  spdlog::info("detecting the {} board in {} cameras x {} frames", board.type, take.cameras.size(),
               take.frame_count);
  if (!DetectBoardInTake(take, board, options, det, error)) return false;
  std::string cache_error;
  std::error_code ec;
  const std::filesystem::path cache_dir = std::filesystem::path(cache).parent_path();
  if (!cache_dir.empty()) std::filesystem::create_directories(cache_dir, ec);
  if (!WriteDetections(cache, board, *det, &cache_error))
    spdlog::warn("cannot cache detections: {}", cache_error);
  return true;
}

// The takes of --intrinsics-take: DIR itself when it is a take, else its sub-folders that are.
std::vector<std::string> IntrinsicsTakeDirs(const std::string& dir) {
  Take probe;
  std::string why;
  ReadTakeOptions quick;
  quick.verify_frames = false;
  if (ReadTake(dir, quick, &probe, &why)) return {dir};
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.is_directory() && ReadTake(e.path().string(), quick, &probe, &why))
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  if (out.empty())
    throw CommandError{dir + ": not a take, and holds no take folders (" + why + ")"};
  return out;
}

// Intrinsics (with their covariance) of every camera seen in the intrinsics take(s); the first
// take that calibrates a camera wins.
std::vector<IntrinsicsPrior> IntrinsicsFromTakes(const CalibrateArgs& a, const Board& board,
                                                 const RigCalibrationOptions& options) {
  std::vector<IntrinsicsPrior> priors;
  const std::vector<std::string> dirs = IntrinsicsTakeDirs(a.intrinsics_take);
  for (size_t i = 0; i < dirs.size(); ++i) {
    std::string error;
    const Take take = ReadTakeOrFail(dirs[i], /*verify_frames=*/false);
    TakeDetections det;
    const std::string cache = a.out + ".intrinsics-" +
                              std::filesystem::path(dirs[i]).filename().string() +
                              ".detections.json";
    if (!LoadOrDetect(a, cache, take, board, &det, &error)) throw CommandError{error};
    std::vector<IntrinsicsPrior> found;
    std::vector<IntrinsicsTakeSummary> summaries;
    std::vector<std::string> skipped;
    if (!CalibrateIntrinsicsTake(board, det, options, options.intrinsics.min_frames + 1,
                                 "intrinsics take " + dirs[i], &found, &summaries, &skipped,
                                 &error))
      throw CommandError{error};
    for (const IntrinsicsTakeSummary& s : summaries)
      spdlog::info(
          "intrinsics take {}: {} RMS {:.3f} px over {} views, coverage {:.0f}%, fx {:.2f} px "
          "+- {:.2f} ({:.2f}%), cx +- {:.2f}, cy +- {:.2f} px",
          dirs[i], s.camera, s.rms_px, s.frames_used, 100 * s.coverage,
          found[&s - summaries.data()].camera.fx(), s.uncertainty.fx_std_px,
          s.uncertainty.focal_std_percent, s.uncertainty.cx_std_px, s.uncertainty.cy_std_px);
    for (const std::string& name : skipped)
      spdlog::info("intrinsics take {}: {} sees the board too rarely; not used", dirs[i], name);
    for (const IntrinsicsPrior& p : found) {
      const bool have = std::any_of(priors.begin(), priors.end(), [&](const IntrinsicsPrior& q) {
        return q.camera.name == p.camera.name;
      });
      if (have)
        spdlog::info("intrinsics take {}: {} already calibrated from an earlier take", dirs[i],
                     p.camera.name);
      else
        priors.push_back(p);
    }
  }
  return priors;
}

// A rig in any format `rig convert` reads (told apart by its name and content).
Rig ReadAnyRig(const std::string& path) {
  const auto format = GuessRigFormat(path);
  if (!format) throw CommandError{path + ": unknown rig format"};
  Rig rig;
  std::string error;
  if (!ReadRigAs(path, *format, {}, &rig, &error)) throw CommandError{error};
  return rig;
}

// Per camera how well it is known, then the warnings (what to record).
void LogUncertainty(const CalibrationUncertainty& u) {
  if (!u.computed) {
    spdlog::warn("no uncertainty: {}", u.message);
    return;
  }
  spdlog::info("uncertainty (1 std, residual sigma {:.3f} px, relative to {}):", u.sigma_px,
               u.gauge_camera);
  for (const CameraUncertainty& c : u.cameras)
    spdlog::info(
        "  {}: fx {:.2f} px ({:.2f}%), cx {:.2f} cy {:.2f} px, rotation {:.3f} deg, centre "
        "{:.1f} mm, projection at {:.2f} m median {:.3f} max {:.3f} px{}",
        c.name, c.fx_std_px, c.focal_std_percent, c.cx_std_px, c.cy_std_px, c.rotation_std_deg,
        c.centre_std_mm, c.working_distance_m, c.projection_std_median_px, c.projection_std_max_px,
        c.intrinsics_fixed ? " (intrinsics fixed)" : "");
  for (const std::string& w : u.warnings) spdlog::warn("{}", w);
}

// The rig calibration's options from the command line; `args` is `a` with the detection cache
// path filled in (the intrinsics takes are detected with it). Bad values are a CommandError.
RigCalibrationOptions OptionsFromArgs(const CalibrateArgs& a, const CalibrateArgs& args,
                                      const Board& board) {
  RigCalibrationOptions options;
  options.intrinsics.num_dist = a.num_dist;
  options.intrinsics.fix_principal_point = a.fix_principal_point;
  options.intrinsics.fix_aspect_ratio = a.fix_aspect_ratio;
  options.intrinsics.zero_tangential = a.zero_tangential;
  options.intrinsics.max_frames = a.max_frames;
  options.refine_intrinsics = !a.fix_intrinsics;
  options.estimate_time_offsets = a.time_offsets || a.rolling_shutter;
  options.estimate_rolling_shutter = a.rolling_shutter;
  options.estimate_board_warp = a.board_warp;
  options.floor_frame = a.floor_frame;
  options.num_threads = a.threads;
  options.loss_scale_px = a.loss_scale_px;
  if (!a.intrinsics.empty()) options.initial_intrinsics = ReadAnyRig(a.intrinsics);
  if (!a.initial_rig.empty()) options.initial_poses = ReadAnyRig(a.initial_rig);
  if (!a.intrinsics_take.empty()) {
    options.intrinsics_priors = IntrinsicsFromTakes(args, board, options);
    options.fix_prior_intrinsics = !a.intrinsics_prior;
  }
  try {
    options.Check();
  } catch (const std::invalid_argument& e) {
    throw CommandError{e.what()};
  }
  return options;
}

// Warns about the camera that fits alone but worst in the rig, when it is a hint that the
// cameras are not synchronised.
void WarnAboutUnsynchronisedCamera(const RigCalibrationSummary& summary) {
  // A camera that fits alone but not in the rig usually saw the moving board at another instant
  // than the others (caliscope's webcams: 1.19 px in the rig against 0.2 px alone).
  const CameraCalibrationStats* misfit = nullptr;
  for (const CameraCalibrationStats& c : summary.cameras)
    if (c.intrinsics_rms_px > 0 && c.rms_px > 0.5 && c.rms_px > 2.5 * c.intrinsics_rms_px &&
        (!misfit || c.rms_px / c.intrinsics_rms_px > misfit->rms_px / misfit->intrinsics_rms_px))
      misfit = &c;
  if (misfit)
    spdlog::warn(
        "camera {}: {:.2f} px in the rig against {:.2f} px on its own; if the cameras are "
        "not hardware-synchronised, try --estimate-time-offsets",
        misfit->name, misfit->rms_px, misfit->intrinsics_rms_px);
}

// Writes the coverage, residual and uncertainty pictures per camera and the top-down plot into
// --pictures (default: the report's folder), staged in `staged`. Returns the folder, or "" when
// no pictures are wanted.
std::string WritePictures(const CalibrateArgs& a, const TakeDetections& det, const Rig& rig,
                          const RigCalibrationSummary& summary, StagedFiles* staged_files) {
  StagedFiles& staged = *staged_files;
  std::string error;
  std::string pictures = a.pictures;
  if (pictures.empty() && !a.report.empty())
    pictures = std::filesystem::path(a.report).parent_path().string();
  if (pictures.empty() && !a.report.empty()) pictures = ".";
  if (!pictures.empty()) {
    for (size_t c = 0; c < det.camera_names.size(); ++c) {
      const std::string p =
          (std::filesystem::path(pictures) / ("coverage_" + det.camera_names[c] + ".png")).string();
      if (!WriteImageAtomic(staged.Stage(p), CoverageHeatMap(det, static_cast<int>(c)), &error))
        throw CommandError{error};
    }
    for (size_t c = 0; c < summary.cameras.size(); ++c) {
      const std::string p =
          (std::filesystem::path(pictures) / ("residuals_" + summary.cameras[c].name + ".png"))
              .string();
      const cv::Mat image = ResidualMapImage(summary.cameras[c], rig.cameras[c].image_width,
                                             rig.cameras[c].image_height);
      if (!WriteImageAtomic(staged.Stage(p), image, &error)) throw CommandError{error};
    }
    for (const CameraUncertainty& u : summary.uncertainty.cameras) {
      const int c = rig.Find(u.name);
      if (c < 0 || u.map_cols == 0) continue;
      const std::string p =
          (std::filesystem::path(pictures) / ("uncertainty_" + u.name + ".png")).string();
      const cv::Mat image =
          ProjectionUncertaintyImage(u, rig.cameras[c].image_width, rig.cameras[c].image_height);
      if (!WriteImageAtomic(staged.Stage(p), image, &error)) throw CommandError{error};
    }
    const std::string top = (std::filesystem::path(pictures) / "cameras_top.png").string();
    if (!WriteImageAtomic(staged.Stage(top), TopDownPlot(rig, summary), &error))
      throw CommandError{error};
  }
  return pictures;
}

// Logs the solve's summary, the cross-validation, the uncertainty and the per-camera figures.
void LogResults(const CalibrateArgs& a, const RigCalibrationSummary& summary,
                const CrossValidationSummary& cv) {
  spdlog::info("{}", summary.BriefReport());
  spdlog::info("starting poses: {}", summary.initial_poses_source);
  if (cv.computed) spdlog::info("{}", cv.BriefReport());
  LogUncertainty(summary.uncertainty);
  // Where a camera is poorly covered or its focal length loosely known, the linearized std are
  // least trustworthy (caliscope's webcams: the halves differ by up to 20 of their std).
  if (!a.cross_validate && !summary.uncertainty.warnings.empty())
    spdlog::info(
        "these std assume the model fits; --cross-validate checks them against each half of the "
        "take");
  for (const CameraCalibrationStats& c : summary.cameras)
    spdlog::info("{}: intrinsics {}; systematic residual (RMS of the per-cell means) {:.3f} px",
                 c.name, c.intrinsics_source, c.systematic_rms_px);
  if (summary.rolling_shutter_estimated)
    for (const CameraCalibrationStats& c : summary.cameras)
      spdlog::info("{}: readout {:+.1f} +- {:.1f} ms (top to bottom row)", c.name, c.readout_ms,
                   c.readout_std_ms);
  if (summary.board_warp_estimated)
    spdlog::info("board warp: w_x {:.2f} +- {:.2f} mm, w_y {:.2f} +- {:.2f} mm",
                 1e3 * summary.board_warp_m.x(), 1e3 * summary.board_warp_std_m.x(),
                 1e3 * summary.board_warp_m.y(), 1e3 * summary.board_warp_std_m.y());
}

void RunCalibrate(const CalibrateArgs& a) {
  const std::vector<NamedPath> inputs = {{"--take", a.take},
                                         {"--board", a.board},
                                         {"--intrinsics", a.intrinsics},
                                         {"--intrinsics-take", a.intrinsics_take},
                                         {"--initial-rig", a.initial_rig}};
  RefuseOutputOverInputs({"--out", a.out}, inputs);
  RefuseOutputOverInputs({"--report", a.report}, inputs);
  std::string error;
  Board board;
  if (!ReadBoard(a.board, &board, &error)) throw CommandError{error};
  // verify_frames off: detection decodes every frame anyway.
  const Take take = ReadTakeOrFail(a.take, /*verify_frames=*/false);
  if (a.floor_frame >= take.frame_count)
    UsageError("--floor-frame " + std::to_string(a.floor_frame) + ": " + a.take + " has " +
               std::to_string(take.frame_count) + " frames (0-" +
               std::to_string(take.frame_count - 1) + ")");
  // Every output staged beside its target and renamed into place only when all are complete
  // (the detection cache is not an output: it is written as soon as it exists).
  StagedFiles staged;
  if (!take.timestamps_layout.empty())
    spdlog::info("capture times from timestamps.csv, layout {}", take.timestamps_layout);
  CalibrateArgs args = a;
  if (args.detections.empty()) args.detections = a.out + ".detections.json";
  TakeDetections det;
  if (!LoadOrDetect(args, args.detections, take, board, &det, &error)) throw CommandError{error};
  for (size_t c = 0; c < det.camera_names.size(); ++c)
    spdlog::info("{}: board accepted in {} of {} frames", det.camera_names[c],
                 det.NumAccepted(static_cast<int>(c)), det.num_frames);

  const RigCalibrationOptions options = OptionsFromArgs(a, args, board);
  Rig rig;
  RigCalibrationSummary summary;
  if (!CalibrateRig(board, det, options, &rig, &summary, &error)) throw CommandError{error};
  if (!a.time_offsets) WarnAboutUnsynchronisedCamera(summary);
  CrossValidationSummary cv;
  if (a.cross_validate) {
    spdlog::info("cross-validating: each half of the take calibrated alone");
    if (!CrossValidateRig(board, det, options, rig, CrossValidationOptions(), &summary, &cv))
      spdlog::warn("cross-validation not computed: {}", cv.message);
  }
  if (!a.report.empty() && !WriteCalibrationReport(staged.Stage(a.report), rig, summary, &error,
                                                   a.cross_validate ? &cv : nullptr))
    throw CommandError{error};
  const std::string pictures = WritePictures(a, det, rig, summary, &staged);
  if (!WriteRig(staged.Stage(a.out), rig, &error)) throw CommandError{error};
  CommitOutput(staged);
  if (!a.report.empty()) spdlog::info("wrote {}", a.report);
  if (!pictures.empty())
    spdlog::info("wrote coverage_, residuals_, uncertainty_<camera>.png and cameras_top.png in {}",
                 pictures);
  spdlog::info("wrote {}", a.out);
  LogResults(a, summary, cv);
}

}  // namespace

void RegisterCalibrateCommand(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Calibrate the rig from a take of a waved board");
  cmd->add_option("--take", a->take, "Calibration take folder")->required();
  cmd->add_option("--board", a->board, "board.yaml")->required();
  cmd->add_option("--out", a->out, "Output rig.yaml (replaced only when calibration succeeds)")
      ->required();
  cmd->add_option("--report", a->report, "Write report.json here (and the pictures beside it)");
  cmd->add_option("--pictures", a->pictures,
                  "Folder for coverage_<camera>.png and cameras_top.png");
  cmd->add_option("--floor-frame", a->floor_frame,
                  "Frame where the board lies on the floor: world origin and z up from it "
                  "(default: camera 0)")
      ->check(CLI::Range(-1, std::numeric_limits<int>::max()));
  cmd->add_option("--detections", a->detections, "Detection cache (default <out>.detections.json)");
  cmd->add_flag("--redetect", a->redetect, "Ignore the detection cache");
  cmd->add_option(
      "--intrinsics", a->intrinsics,
      "Start from these intrinsics: any rig `rig convert` reads (rig.yaml, EasyMocap intri.yml, "
      "camera_array.toml of caliscope / anipose / Pose2Sim, Qualisys .qca.txt)");
  cmd->add_option("--initial-rig", a->initial_rig,
                  "Start every camera's pose from this rig (any format `rig convert` reads, e.g. "
                  "caliscope's camera_array.toml) instead of chaining per-frame poses; add "
                  "--intrinsics with the same file to start from its intrinsics too");
  cmd->add_option(
      "--intrinsics-take", a->intrinsics_take,
      "Calibrate the intrinsics first from this take (the board close to each camera), or "
      "from each take folder in it; then hold them fixed in the rig solve");
  cmd->add_flag("--intrinsics-prior", a->intrinsics_prior,
                "With --intrinsics-take: use its intrinsics as a Gaussian prior (their covariance) "
                "instead of fixing them");
  cmd->add_option("--dist", a->num_dist, "Distortion coefficients: 0, 4, 5 or 8")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 4, 5, 8}));
  cmd->add_flag("--fix-principal-point", a->fix_principal_point,
                "Keep the principal point at the image centre");
  cmd->add_flag("--fix-aspect-ratio", a->fix_aspect_ratio, "Keep fy = fx");
  cmd->add_flag("--zero-tangential", a->zero_tangential, "p1 = p2 = 0");
  cmd->add_flag("--fix-intrinsics", a->fix_intrinsics, "Bundle-adjust the poses only");
  cmd->add_flag(
      "--estimate-time-offsets", a->time_offsets,
      "Estimate each camera's offset from its timestamps (unsynchronised cameras, moving board)");
  cmd->add_flag(
      "--estimate-rolling-shutter", a->rolling_shutter,
      "Also estimate each camera's rolling-shutter readout time (implies --estimate-time-offsets)");
  cmd->add_flag("--board-warp", a->board_warp,
                "Estimate the board's warp (a two-parameter paraboloid, as a printed board bends)");
  cmd->add_flag("--cross-validate", a->cross_validate,
                "Calibrate each half of the take alone and compare: a camera whose halves disagree "
                "beyond their std gets its std scaled up and a warning (two more solves)");
  cmd->add_option("--max-frames", a->max_frames, "Views per camera for the intrinsics (0 = all)")
      ->capture_default_str()
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--frame-step", a->frame_step, "Detect in every N-th frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--loss-scale-px", a->loss_scale_px, "Huber loss scale, px")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--threads", a->threads, "Threads for detection and the solver")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  cmd->callback([a] { RunCalibrate(*a); });
}

}  // namespace mvcap
