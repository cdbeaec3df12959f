// `mvcap run pipeline.yaml [--stages track,animate] [--force] [--jobs N]`: every stage of every
// take of a pipeline file on this machine, skipping parts whose manifests match
// (pipeline/stage_runner.h).

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <sstream>

#include "apps/commands.h"
#include "pipeline/batch_plan.h"
#include "pipeline/pipeline_spec.h"

namespace mvcap {
namespace {

struct RunArgs {
  std::string pipeline, stages, take;
  bool force = false;
  int jobs = 1;
};

std::vector<std::string> SplitStages(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  for (const std::string& stage : out) {
    const auto& known = PipelineStageNames();
    if (std::find(known.begin(), known.end(), stage) == known.end())
      throw CLI::ValidationError("--stages",
                                 "unknown stage '" + stage + "' (track, animate, texture)");
  }
  return out;
}

void RunPipeline(const RunArgs& a) {
  const std::vector<std::string> only = SplitStages(a.stages);
  std::vector<TakeSpec> takes;
  std::string error;
  if (!ReadPipelineFile(a.pipeline, &takes, &error)) throw CommandError{error};
  if (!a.take.empty()) {
    std::vector<TakeSpec> one;
    for (const TakeSpec& t : takes)
      if (t.name == a.take) one.push_back(t);
    if (one.empty()) throw CommandError{a.pipeline + ": no take named " + a.take};
    takes = one;
  }
  const BatchPlan plan = MakeBatchPlan(takes, only);
  LocalRunOptions options;
  options.workers = a.jobs;
  options.part.force = a.force;
  options.on_task = [](const std::string& line) { spdlog::info("{}", line); };
  const BatchRunSummary summary = RunBatchLocally(plan, options);
  spdlog::info("{}", summary.BriefReport());
  if (!summary.failures.empty()) {
    for (size_t i = 1; i < summary.failures.size(); ++i) spdlog::error("{}", summary.failures[i]);
    throw CommandError{
        summary.failures.front() +
        (summary.failures.size() > 1
             ? " (and " + std::to_string(summary.failures.size() - 1) + " more failures above)"
             : "")};
  }
}

}  // namespace

void RegisterRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run",
                                     "Run a pipeline file's stages (track, animate, texture) for "
                                     "its takes; finished parts are skipped");
  cmd->add_option("pipeline", args->pipeline, "pipeline.yaml (see pipeline/pipeline_spec.h)")
      ->required();
  cmd->add_option("--stages", args->stages,
                  "Only these stages, comma-separated (the others must be done)");
  cmd->add_option("--take", args->take, "Only the take of this name");
  cmd->add_flag("--force", args->force, "Redo the selected stages even when their manifests match");
  cmd->add_option("--jobs", args->jobs, "Parts run at once (chunks, takes)")
      ->check(CLI::Range(1, 256));
  cmd->callback([args] { RunPipeline(*args); });
}

}  // namespace mvcap
