// `mvcap track`: silhouettes + per-frame pose fitting of the template to a take; writes
// joints.csv, motion.bvh, template_mesh/NNNNNN.ply, report.json and overlay videos.

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>

#include "apps/cli_util.h"
#include "apps/commands.h"
#include "apps/outputs.h"
#include "calibration/rig.h"
#include "capture/take.h"
#include "core/atomic_file.h"
#include "deform/skinned_mesh.h"
#include "studio/body_generator.h"
#include "tracking/gltf_template.h"
#include "tracking/rig_video_fit.h"
#include "tracking/stable_background.h"
#include "tracking/take_tracker.h"
#include "tracking/tracker_state_io.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

struct TrackArgs {
  std::string take, rig, templ, cameras, out, continue_from, hull_box;
  int max_frames = -1, first_frame = 0, save_state_after = -1;
  bool no_overlays = false, no_meshes = false, masks = false, fit_rig = false;
  bool stable_background = false, hull_cut = false;
  bool adapt_shape = true, refine_surface = true;
  bool backward_pass = true, recovery = true;
  double failure_iou = -1;  ///< < 0: the tracker's default
  std::string pose_solver = "lm";
};

// --stable-background: every camera of the take without a clean plate gets one from the most
// stable run of samples (tracking/stable_background.h, default options), written to
// OUT/background/<camera>.png (through a temporary name) and set as the take's plate, so TrackTake
// uses it instead of its temporal median.
void MakeStablePlates(const std::string& out_dir, const std::string& shown_dir, Take* take) {
  const fs::path dir = fs::path(out_dir) / "background";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw CommandError{dir.string() + ": cannot create the folder"};
  for (int c = 0; c < static_cast<int>(take->cameras.size()); ++c) {
    TakeCamera& tc = take->cameras[c];
    if (!tc.background.empty() && fs::exists(take->BackgroundPath(c))) continue;
    cv::Mat plate;
    std::string error;
    if (!StableBackgroundFromVideo(take->VideoPath(c), StableBackgroundOptions{}, &plate, &error))
      throw CommandError{error};
    const fs::path png = dir / (tc.name + ".png");
    const fs::path tmp = TemporaryPathKeepingExtension(png.string());
    if (!cv::imwrite(tmp.string(), plate)) throw CommandError{tmp.string() + ": cannot write"};
    if (!RenameIntoPlace(tmp.string(), png.string(), &error)) throw CommandError{error};
    tc.background = fs::absolute(png).string();  // absolute: Take::BackgroundPath keeps it
    spdlog::info("{}: stable background written to {}/background/{}.png", tc.name, shown_dir,
                 tc.name);
  }
}

// The template, chosen by extension: a glTF 2.0 skinned mesh (.glb / .gltf, bones mapped to the
// standard joints, tracking/gltf_template.h), a skinned-mesh JSON sidecar with the PLY next to it
// (.json or .ply, deform/skinned_mesh.h), or the studio's template body when none is given.
SkinnedMesh LoadTemplate(const std::string& path) {
  if (path.empty()) {
    spdlog::info("no --template: generating the studio's template body");
    return GenerateBody(BodyParams::Template());
  }
  const fs::path p(path);
  if (p.extension() == ".glb" || p.extension() == ".gltf") {
    SkinnedMesh body;
    std::string error;
    GltfTemplateReport report;
    if (!ReadGltfTemplate(path, GltfTemplateOptions{}, &body, &error, &report))
      throw CommandError{error};
    spdlog::info("{}", report.BriefReport());
    for (size_t b = 0; b < report.bone_names.size(); ++b)
      spdlog::debug("bone {} -> {}", report.bone_names[b], report.mapped_to[b]);
    return body;
  }
  fs::path json = p, ply = p;
  if (p.extension() == ".json") {
    ply.replace_extension(".ply");
  } else {
    json.replace_extension(".json");
  }
  SkinnedMesh body;
  std::string error;
  if (!ReadSkinnedMesh(ply.string(), json.string(), &body, &error)) throw CommandError{error};
  return body;
}

// --continue-from: the tracker state after frame first_frame - 1 (tracking/tracker_state_io.h).
TrackContinuation ReadContinuationState(const TrackArgs& a) {
  if (a.adapt_shape)
    UsageError("--continue-from needs --no-adapt-shape (the state belongs to its body)");
  TrackContinuation c;
  std::string error;
  if (!ReadTrackerState(a.continue_from, &c, &error)) UsageError(error);
  if (c.frame != a.first_frame - 1)
    UsageError(a.continue_from + ": the state after frame " + std::to_string(c.frame) +
               " does not continue at --first-frame " + std::to_string(a.first_frame));
  return c;
}

// --hull-box: another run's hull_box.json. Its box is used when a frame before --first-frame
// found it (a run over the whole range would have cut these frames with it); a box found at a
// later frame, or none, leaves the box to this run's own frames. Bad usage when unreadable.
void ReadGivenHullBox(const TrackArgs& a, TakeTrackOptions* options) {
  if (!a.hull_cut) UsageError("--hull-box needs --hull-cut");
  std::ifstream in(a.hull_box);
  const nlohmann::json j = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
  if (!in || j.is_discarded() || j.value("format", "") != "mvcap-hull-box" || !j.contains("found"))
    UsageError(a.hull_box + ": not a hull_box.json of mvcap track --hull-cut");
  if (!j["found"].get<bool>()) return;
  const int frame = j.value("frame", -1);
  const auto lo = j.value("min_m", std::vector<double>{}),
             hi = j.value("max_m", std::vector<double>{});
  if (frame < 0 || lo.size() != 3 || hi.size() != 3)
    UsageError(a.hull_box + ": no frame, min_m or max_m");
  if (frame >= a.first_frame) return;
  options->given_hull_box = Eigen::AlignedBox3d(Eigen::Vector3d(lo[0], lo[1], lo[2]),
                                                Eigen::Vector3d(hi[0], hi[1], hi[2]));
  options->given_hull_box_frame = frame;
}

void RunTrack(const TrackArgs& a) {
  RefuseOutputOverInputs({"--out", a.out}, {{"--take", a.take},
                                            {"--rig", a.rig},
                                            {"--template", a.templ},
                                            {"--continue-from", a.continue_from},
                                            {"--hull-box", a.hull_box}});
  std::optional<TrackContinuation> continuation;
  if (!a.continue_from.empty()) continuation = ReadContinuationState(a);
  TakeTrackOptions given_hull;  // only its given_hull_box fields
  if (!a.hull_box.empty()) ReadGivenHullBox(a, &given_hull);
  const std::unique_ptr<StagedFolder> staged = StageOutputFolder(a.out);
  Take take = ReadTakeOrFail(a.take, /*verify_frames=*/false);
  Rig rig = ReadRigOrFail(a.rig);
  std::string error;
  if (a.fit_rig) {
    std::vector<std::string> notes;
    if (!FitRigToTake(take, RigVideoFitOptions{}, &rig, &notes, &error))
      throw CommandError{a.rig + ": " + error};
    for (const std::string& n : notes) spdlog::info("rig fitted to the video: {}", n);
  }
  const SkinnedMesh body = LoadTemplate(a.templ);
  if (a.stable_background) MakeStablePlates(staged->path(), a.out, &take);
  TakeTrackOptions options;
  options.cameras = SplitCommaList(a.cameras);
  options.max_frames = a.max_frames;
  options.first_frame = a.first_frame;
  options.write_overlays = !a.no_overlays;
  options.write_meshes = !a.no_meshes;
  options.write_masks = a.masks;
  options.hull_cut = a.hull_cut;
  options.given_hull_box = given_hull.given_hull_box;
  options.given_hull_box_frame = given_hull.given_hull_box_frame;
  if (a.failure_iou >= 0) options.tracker.failure_iou = a.failure_iou;
  options.adapt_shape = a.adapt_shape;
  options.refine_surface = a.refine_surface;
  options.backward_pass = a.backward_pass;
  options.tracker.recovery_hypotheses = a.recovery;
  options.tracker.solver = a.pose_solver == "ceres" ? TrackerOptions::Solver::kCeres
                                                    : TrackerOptions::Solver::kHandRolled;
  if (continuation) {
    options.initial_state = continuation->state;
    options.earlier_confidences = continuation->confidences;
  }
  options.save_state_after_frame = a.save_state_after;
  TrackReport report;
  if (!TrackTake(take, rig, body, options, staged->path(), &report, &error))
    throw CommandError{staged->InTermsOfTarget(error)};
  CommitOutput(*staged);
  std::ostringstream ious;
  ious.precision(4);
  for (size_t c = 0; c < report.cameras.size(); ++c)
    ious << (c ? " " : "") << report.cameras[c] << "=" << report.MeanIoU(static_cast<int>(c));
  spdlog::info("tracked {} frames at {:.1f} frames/s (silhouettes + fit); mean IoU {}",
               report.frames.size(), report.fps, ious.str());
  const auto extra = [&](const char* key) {
    return report.extra.count(key) ? report.extra.at(key) : 0.0;
  };
  spdlog::info(
      "{:g} re-initializations, {:g} recoveries, {:g} frames replaced by the backward pass",
      extra("reinitializations"), extra("recoveries"), extra("backward_frames"));
  for (const std::string& n : report.notes) {
    const bool body_note = n.rfind("shape ", 0) == 0 || n.rfind("surface ", 0) == 0;
    if (body_note)
      spdlog::info("{}", n);
    else
      spdlog::debug("{}", n);
  }
  spdlog::info("wrote {}/joints.csv, motion.bvh, template_mesh/, report.json{}", a.out,
               a.adapt_shape ? ", template_adapted.ply/.json" : "");
}

}  // namespace

void RegisterTrackCommand(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* cmd = app.add_subcommand("track", "Fit the template to every frame of a take");
  cmd->add_option("--take", args->take, "Take folder")->required();
  cmd->add_option("--rig", args->rig, "rig.yaml")->required();
  cmd->add_option("--template", args->templ,
                  "Template: skinned .glb/.gltf, or a skinned-mesh .json sidecar + .ply; "
                  "default: the studio template");
  cmd->add_option("--cameras", args->cameras, "Cameras to fit, comma-separated (default: all)");
  cmd->add_option("--out", args->out, "Output folder")->required();
  cmd->add_option("--first-frame", args->first_frame, "First frame index")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--max-frames", args->max_frames, "At most this many frames")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-overlays", args->no_overlays, "Do not write overlay videos");
  cmd->add_flag("--no-meshes", args->no_meshes, "Do not write template_mesh/*.ply");
  cmd->add_flag("--masks", args->masks, "Also write the silhouette videos");
  cmd->add_flag("--fit-rig-to-videos", args->fit_rig,
                "Scale the intrinsics of a camera whose video was resampled (size within 2% of the "
                "rig's, e.g. 1080 vs 1088 px wide) to the video's size");
  cmd->add_flag(
      "--stable-background", args->stable_background,
      "Cameras without a clean plate: background from the most stable run of 8 of every "
      "2nd frame (written to OUT/background/) instead of the temporal median, which keeps "
      "a performer who stands still");
  cmd->add_flag("--hull-cut", args->hull_cut,
                "Cut each fitted camera's silhouette to the visual hull of the other views "
                "(removes reflections, background people and ghosts; tracking/hull_consistency.h)");
  cmd->add_option("--hull-box", args->hull_box,
                  "With --hull-cut: the hull_box.json of the run this one continues; its box, if a "
                  "frame before --first-frame found it, instead of finding one");
  cmd->add_option("--failure-iou", args->failure_iou,
                  "Try the recovery starts when the IoU falls below this in several cameras "
                  "(default 0.75; lower for noisy real silhouettes); once a camera has 10 "
                  "frames, 0.1 below its own median instead")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--adapt-shape,!--no-adapt-shape", args->adapt_shape,
                "Adapt the template's segment lengths and girths to the performer on the first 6 "
                "frames (every 2nd) before tracking; writes OUT/template_adapted.ply/.json "
                "(default on)");
  cmd->add_flag("!--no-refine-surface", args->refine_surface,
                "With the shape adaptation: do not fit the template's surface (vertex offsets "
                "along the normals, up to 3 cm) to the silhouettes' outlines on those frames");
  cmd->add_flag("!--no-backward-pass", args->backward_pass,
                "Do not re-track spans of suspect frames backwards from the good frame after them");
  cmd->add_option("--continue-from", args->continue_from,
                  "Continue a track: start in the tracker state of this file (another run's "
                  "tracker_state.json after frame --first-frame - 1) instead of initializing; "
                  "needs --no-adapt-shape");
  cmd->add_option("--save-state-after", args->save_state_after,
                  "Write the tracker's state after this frame to OUT/tracker_state.json (for a "
                  "run that continues with --continue-from)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_flag("!--no-recovery", args->recovery,
                "On a failed frame, re-initialize from the visual hull only (no fits from the "
                "previous pose or with the limbs swapped)");
  cmd->add_option("--pose-solver", args->pose_solver,
                  "Per-frame pose solver: lm (the hand-rolled Levenberg-Marquardt, default) or "
                  "ceres (Ceres' Levenberg-Marquardt on the same residuals)")
      ->check(CLI::IsMember({"lm", "ceres"}));
  cmd->callback([args] { RunTrack(*args); });
}

}  // namespace mvcap
