// `mvcap blender --results DIR [--take DIR] [--rig rig.yaml] --out take.blend [--abc take.abc]
// [--fbx take.fbx]`: a whole take as one Blender scene (export/blender_scene.h).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "apps/commands.h"
#include "apps/outputs.h"
#include "export/blender_scene.h"

namespace mvcap {

void RegisterBlenderCommand(CLI::App& app) {
  auto options = std::make_shared<BlenderSceneOptions>();
  CLI::App* cmd = app.add_subcommand(
      "blender",
      "Open a take's results in Blender: cameras, floor, skeleton, animated scan and "
      "template in one .blend (Debian's blender, headless), optionally .abc and .fbx");
  cmd->add_option("--results", options->results_dir,
                  "Results folder (mvcap demo's, or a track/animate output folder)")
      ->required();
  cmd->add_option("--take", options->take_dir, "Take folder: the cameras' videos as backgrounds");
  cmd->add_option("--rig", options->rig, "rig.yaml (default: the one in the results folder)");
  cmd->add_option("--out", options->blend, "The .blend to write")->required();
  cmd->add_option("--abc", options->abc,
                  "Also write Alembic: animated scan and template as point caches, the cameras");
  cmd->add_option("--fbx", options->fbx,
                  "Also write FBX: the armature with its animation, the scan with shape keys");
  cmd->add_option("--blender", options->blender, "Blender executable (default: blender)");
  cmd->add_flag(
      "--no-floor", [options](int64_t) { options->floor = false; }, "No floor plane");
  cmd->callback([options] {
    const std::vector<NamedPath> inputs = {{"--results", options->results_dir},
                                           {"--take", options->take_dir},
                                           {"--rig", options->rig}};
    RefuseOutputOverInputs({"--out", options->blend}, inputs);
    RefuseOutputOverInputs({"--fbx", options->fbx}, inputs);
    RefuseOutputOverInputs({"--abc", options->abc}, inputs);
    BlenderSceneSummary summary;
    std::string error;
    if (!BuildBlenderScene(*options, &summary, &error)) throw CommandError{error};
    spdlog::info("{}", summary.BriefReport());
  });
}

}  // namespace mvcap
