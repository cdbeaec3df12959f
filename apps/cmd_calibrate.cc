// `mvcap calibrate --take DIR --board board.yaml --out rig.yaml [--report report.json]
//  [--floor-frame N] ...`: detects the board in a calibration take and calibrates the rig.

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "apps/commands.h"
#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/calibration_report.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rig_convert.h"
#include "capture/take.h"

namespace mvcap {
namespace {

struct CalibrateArgs {
  std::string take, board, out, report, pictures, detections, intrinsics;
  int floor_frame = -1;
  int num_dist = 5;
  bool fix_principal_point = false, fix_aspect_ratio = false, zero_tangential = false;
  bool fix_intrinsics = false, redetect = false, time_offsets = false;
  int frame_step = 1;
  int threads = 2;
  int max_frames = 40;
  double loss_scale_px = 1.0;
};

// Detections for a take: from the cache when it matches the take's cameras and frames.
bool LoadOrDetect(const CalibrateArgs& a, const Take& take, const Board& board,
                  TakeDetections* det, std::string* error) {
  if (!a.redetect && std::filesystem::exists(a.detections)) {
    std::string why;
    if (ReadDetections(a.detections, board, det, &why)) {
      bool same = det->num_frames == take.frame_count && det->camera_names.size() == take.cameras.size();
      for (size_t c = 0; same && c < take.cameras.size(); ++c)
        same = det->camera_names[c] == take.cameras[c].name && det->image_widths[c] == take.cameras[c].width &&
               det->image_heights[c] == take.cameras[c].height;
      if (same) {
        spdlog::info("using cached detections {}", a.detections);
        // The take's timestamps are authoritative (older caches carry none).
        det->timestamps_ns = TakeTimestampsNs(take);
        return true;
      }
      spdlog::info("{}: made for another take; detecting again", a.detections);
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
  if (!WriteDetections(a.detections, board, *det, &cache_error))
    spdlog::warn("cannot cache detections: {}", cache_error);
  return true;
}

void RunCalibrate(const CalibrateArgs& a) {
  std::string error;
  Board board;
  if (!ReadBoard(a.board, &board, &error)) throw CommandError{error};
  Take take;
  ReadTakeOptions read_options;
  read_options.verify_frames = false;  // detection decodes every frame anyway
  if (!ReadTake(a.take, read_options, &take, &error)) throw CommandError{error};
  CalibrateArgs args = a;
  if (args.detections.empty()) args.detections = a.out + ".detections.json";
  TakeDetections det;
  if (!LoadOrDetect(args, take, board, &det, &error)) throw CommandError{error};
  for (size_t c = 0; c < det.camera_names.size(); ++c)
    spdlog::info("{}: board accepted in {} of {} frames", det.camera_names[c], det.NumAccepted(static_cast<int>(c)),
                 det.num_frames);

  RigCalibrationOptions options;
  options.intrinsics.num_dist = a.num_dist;
  options.intrinsics.fix_principal_point = a.fix_principal_point;
  options.intrinsics.fix_aspect_ratio = a.fix_aspect_ratio;
  options.intrinsics.zero_tangential = a.zero_tangential;
  options.intrinsics.max_frames = a.max_frames;
  options.refine_intrinsics = !a.fix_intrinsics;
  options.estimate_time_offsets = a.time_offsets;
  options.floor_frame = a.floor_frame;
  options.num_threads = a.threads;
  options.loss_scale_px = a.loss_scale_px;
  if (!a.intrinsics.empty()) {
    const auto format = GuessRigFormat(a.intrinsics);
    if (!format) throw CommandError{a.intrinsics + ": unknown rig format"};
    if (!ReadRigAs(a.intrinsics, *format, {}, &options.initial_intrinsics, &error)) throw CommandError{error};
  }
  try {
    options.Check();
  } catch (const std::invalid_argument& e) {
    throw CommandError{e.what()};
  }
  Rig rig;
  RigCalibrationSummary summary;
  if (!CalibrateRig(board, det, options, &rig, &summary, &error)) throw CommandError{error};
  // A camera that fits alone but not in the rig usually saw the moving board at another instant
  // than the others (caliscope's webcams: 1.19 px in the rig against 0.2 px alone).
  const CameraCalibrationStats* misfit = nullptr;
  for (const CameraCalibrationStats& c : summary.cameras)
    if (c.intrinsics_rms_px > 0 && c.rms_px > 0.5 && c.rms_px > 2.5 * c.intrinsics_rms_px &&
        (!misfit || c.rms_px / c.intrinsics_rms_px > misfit->rms_px / misfit->intrinsics_rms_px))
      misfit = &c;
  if (misfit && !a.time_offsets)
    spdlog::warn(
        "camera {}: {:.2f} px in the rig against {:.2f} px on its own; if the cameras are "
        "not hardware-synchronised, try --estimate-time-offsets",
        misfit->name, misfit->rms_px, misfit->intrinsics_rms_px);
  // Reports and pictures first, rig.yaml last: a failure anywhere leaves an existing rig.yaml.
  auto parent_dir = [](const std::string& p) {
    const std::filesystem::path dir = std::filesystem::path(p).parent_path();
    std::error_code ec;
    if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  };
  if (!a.report.empty()) {
    parent_dir(a.report);
    if (!WriteCalibrationReport(a.report, rig, summary, &error)) throw CommandError{error};
    spdlog::info("wrote {}", a.report);
  }
  std::string pictures = a.pictures;
  if (pictures.empty() && !a.report.empty())
    pictures = std::filesystem::path(a.report).parent_path().string();
  if (pictures.empty() && !a.report.empty()) pictures = ".";
  if (!pictures.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(pictures, ec);
    for (size_t c = 0; c < det.camera_names.size(); ++c) {
      const std::string p = (std::filesystem::path(pictures) / ("coverage_" + det.camera_names[c] + ".png")).string();
      if (!WriteImageAtomic(p, CoverageHeatMap(det, static_cast<int>(c)), &error)) throw CommandError{error};
    }
    const std::string top = (std::filesystem::path(pictures) / "cameras_top.png").string();
    if (!WriteImageAtomic(top, TopDownPlot(rig, summary), &error)) throw CommandError{error};
    spdlog::info("wrote coverage_<camera>.png and cameras_top.png in {}", pictures);
  }
  parent_dir(a.out);
  if (!WriteRig(a.out, rig, &error)) throw CommandError{error};
  spdlog::info("wrote {}", a.out);
  spdlog::info("{}", summary.BriefReport());
}

}  // namespace

void RegisterCalibrateCommand(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Calibrate the rig from a take of a waved board");
  cmd->add_option("--take", a->take, "Calibration take folder")->required();
  cmd->add_option("--board", a->board, "board.yaml")->required();
  cmd->add_option("--out", a->out, "Output rig.yaml (replaced only when calibration succeeds)")->required();
  cmd->add_option("--report", a->report, "Write report.json here (and the pictures beside it)");
  cmd->add_option("--pictures", a->pictures, "Folder for coverage_<camera>.png and cameras_top.png");
  cmd->add_option("--floor-frame", a->floor_frame,
                  "Frame where the board lies on the floor: world origin and z up from it (default: camera 0)");
  cmd->add_option("--detections", a->detections, "Detection cache (default <out>.detections.json)");
  cmd->add_flag("--redetect", a->redetect, "Ignore the detection cache");
  cmd->add_option("--intrinsics", a->intrinsics, "Start from these intrinsics (rig.yaml / toml / EasyMocap)");
  cmd->add_option("--dist", a->num_dist, "Distortion coefficients: 0, 4, 5 or 8")->capture_default_str();
  cmd->add_flag("--fix-principal-point", a->fix_principal_point, "Keep the principal point at the image centre");
  cmd->add_flag("--fix-aspect-ratio", a->fix_aspect_ratio, "Keep fy = fx");
  cmd->add_flag("--zero-tangential", a->zero_tangential, "p1 = p2 = 0");
  cmd->add_flag("--fix-intrinsics", a->fix_intrinsics, "Bundle-adjust the poses only");
  cmd->add_flag(
      "--estimate-time-offsets", a->time_offsets,
      "Estimate each camera's offset from its timestamps (unsynchronised cameras, moving board)");
  cmd->add_option("--max-frames", a->max_frames, "Views per camera for the intrinsics (0 = all)")->capture_default_str();
  cmd->add_option("--frame-step", a->frame_step, "Detect in every N-th frame")->capture_default_str();
  cmd->add_option("--loss-scale-px", a->loss_scale_px, "Huber loss scale, px")->capture_default_str();
  cmd->add_option("--threads", a->threads, "Threads for detection and the solver")->capture_default_str();
  cmd->callback([a] { RunCalibrate(*a); });
}

}  // namespace mvcap
