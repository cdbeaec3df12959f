// `mvcap silhouettes`: background models and silhouettes of a take; writes mask videos and
// per-camera statistics.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "capture/take.h"
#include "tracking/take_tracker.h"

namespace mvcap {
namespace {

struct SilhouetteArgs {
  std::string take, out, rig;
  int median_frames = 25;
  double k_sigma = SilhouetteOptions().k_sigma;
  double texture_factor = SilhouetteOptions().shadow_texture_factor;
  int refine_band_px = SilhouetteOptions().refine_band_px;
};

void RunSilhouettes(const SilhouetteArgs& a) {
  std::vector<NamedPath> inputs = {{"--take", a.take}};
  if (!a.rig.empty()) inputs.push_back({"--rig", a.rig});
  RefuseOutputOverInputs({"--out", a.out}, inputs);
  const std::unique_ptr<StagedFolder> staged = StageOutputFolder(a.out);
  Take take;
  std::string error;
  ReadTakeOptions ro;
  ro.verify_frames = false;
  if (!ReadTake(a.take, ro, &take, &error)) throw CommandError{error};
  Rig rig;
  if (!a.rig.empty() && !ReadRig(a.rig, &rig, &error)) throw CommandError{error};
  SilhouetteOptions options = VideoSilhouetteOptions();
  options.k_sigma = a.k_sigma;
  options.shadow_texture_factor = a.texture_factor;
  options.refine_band_px = a.refine_band_px;
  std::vector<SilhouetteTakeStats> stats;
  if (!ExtractTakeSilhouettes(take, a.rig.empty() ? nullptr : &rig, options, a.median_frames,
                              staged->path(), &stats, &error))
    throw CommandError{staged->InTermsOfTarget(error)};
  CommitOutput(*staged);
  for (const SilhouetteTakeStats& s : stats)
    spdlog::info(
        "{}: {} background, {} frames ({} empty), noise {:.2f}, threshold {:.1f}, "
        "mean silhouette {:.0f} px",
        s.camera, s.background, s.frames, s.empty_frames, s.mean_noise_sigma, s.mean_threshold,
        s.mean_silhouette_px);
  spdlog::info("wrote {}/silhouettes/", a.out);
}

}  // namespace

void RegisterSilhouettesCommand(CLI::App& app) {
  auto args = std::make_shared<SilhouetteArgs>();
  CLI::App* cmd = app.add_subcommand("silhouettes", "Silhouettes of the performer in a take");
  cmd->add_option("--take", args->take, "Take folder")->required();
  cmd->add_option("--out", args->out, "Output folder")->required();
  cmd->add_option("--rig", args->rig,
                  "The take's rig.yaml: the multi-view floor test of cast shadows (world z = 0)");
  cmd->add_option("--median-frames", args->median_frames,
                  "Frames for the temporal-median background of cameras without a clean plate")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--k-sigma", args->k_sigma, "Chroma threshold in noise sigmas")
      ->check(CLI::Range(1e-3, 1e6));
  cmd->add_option("--texture-factor", args->texture_factor,
                  "Shadow texture test: residual threshold in noise variances")
      ->check(CLI::Range(1e-3, 1e6));
  cmd->add_option("--refine-band", args->refine_band_px,
                  "Boundary refinement band, pixels (0 = off)")
      ->check(CLI::Range(0, 1000));
  cmd->callback([args] { RunSilhouettes(*args); });
}

}  // namespace mvcap
