// `mvcap batch submit|status|resume|task`: many takes as Slurm job arrays (or N local workers)
// through pipeline/slurm_batch.h.

#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <sstream>

#include "apps/cli_util.h"
#include "apps/commands.h"
#include "pipeline/batch_plan.h"
#include "pipeline/pipeline_spec.h"
#include "pipeline/slurm_batch.h"

namespace mvcap {
namespace {

struct BatchArgs {
  std::vector<std::string> pipelines;
  std::string batch, stages, partition, take, stage, part;
  int chunk_frames = -1;  ///< < 0: as the pipeline files say
  int local = 0;          ///< > 0: run here with this many workers instead of Slurm
  int cpus_per_task = 1;
  bool force = false;  ///< submit: redo every task, done or not
};

BatchPlan LoadPlan(const std::string& batch) {
  std::vector<TakeSpec> takes;
  std::vector<std::string> only;
  std::string error;
  if (!ReadBatchFolder(batch, &takes, &only, &error)) throw CommandError{error};
  return MakeBatchPlan(takes, only);
}

/// Runs the batch here (--local N) or submits it to Slurm.
void Dispatch(const BatchArgs& a, const BatchPlan& plan) {
  if (a.local > 0) {
    LocalRunOptions options;
    options.workers = a.local;
    options.on_task = [](const std::string& line) { spdlog::info("{}", line); };
    const BatchRunSummary summary = RunBatchLocally(plan, options);
    spdlog::info("{}", summary.BriefReport());
    for (const std::string& f : summary.failures) spdlog::error("{}", f);
    if (!summary.failures.empty())
      throw CommandError{std::to_string(summary.failures.size()) +
                         " tasks failed; first: " + summary.failures.front()};
    return;
  }
  SlurmOptions options;
  options.partition = a.partition;
  options.cpus_per_task = a.cpus_per_task;
  SubmitSummary summary;
  std::string error;
  const bool ok = SubmitBatchToSlurm(a.batch, plan, options, &summary, &error);
  spdlog::info("{}", summary.BriefReport());
  for (const std::string& e : summary.take_errors) spdlog::error("{}", e);
  if (!ok) throw CommandError{error};
}

void Submit(const BatchArgs& a) {
  std::vector<TakeSpec> takes;
  for (const std::string& file : a.pipelines) {
    std::vector<TakeSpec> more;
    std::string error;
    if (!ReadPipelineFile(file, &more, &error)) throw CommandError{error};
    takes.insert(takes.end(), more.begin(), more.end());
  }
  for (size_t i = 0; i < takes.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (takes[i].name == takes[j].name)
        throw CommandError{"two takes are named " + takes[i].name};
  if (a.chunk_frames >= 0)
    for (TakeSpec& t : takes)
      for (StageSpec& s : t.stages) s.chunk_frames = a.chunk_frames;
  std::string error;
  const std::vector<std::string> only = SplitCommaList(a.stages);
  if (!WriteBatchFolder(a.batch, takes, only, &error)) throw CommandError{error};
  const BatchPlan plan = MakeBatchPlan(takes, only);
  if (a.force) spdlog::info("--force: {} done tasks will run again", ForgetDoneTasks(plan));
  Dispatch(a, plan);
}

void Status(const BatchArgs& a) {
  const BatchPlan plan = LoadPlan(a.batch);
  int counts[5] = {0, 0, 0, 0, 0};
  std::printf("%-16s %-18s %-8s %-12s %s\n", "take", "part", "state", "job", "detail");
  for (const TaskStatus& s : BatchStatus(a.batch, plan)) {
    ++counts[static_cast<int>(s.state)];
    std::printf("%-16s %-18s %-8s %-12s %s\n", s.take.c_str(), s.part.c_str(),
                TaskStateName(s.state), s.job.empty() ? "-" : s.job.c_str(), s.detail.c_str());
  }
  std::printf("%d done, %d pending, %d running, %d failed, %d not run\n", counts[0], counts[1],
              counts[2], counts[3], counts[4]);
}

void Task(const BatchArgs& a) {
  int part = kMergePart;
  if (a.part != "merge") {
    try {
      part = std::stoi(a.part);
    } catch (const std::exception&) {
      throw CLI::ValidationError("--part", "a chunk index or 'merge'");
    }
  }
  const PartResult r = RunBatchTask(a.batch, a.take, a.stage, part, PartRunOptions{});
  spdlog::info("{} {}: {}", a.take, a.stage + (a.part == "merge" ? ".merge" : "." + a.part),
               r.BriefReport());
  if (r.outcome == PartOutcome::kFailed) throw CommandError{r.message};
}

}  // namespace

void RegisterBatchCommand(CLI::App& app) {
  auto a = std::make_shared<BatchArgs>();
  CLI::App* cmd =
      app.add_subcommand("batch", "Many takes through the pipeline on Slurm (or N local workers)");
  cmd->require_subcommand(1);

  CLI::App* submit = cmd->add_subcommand("submit",
                                         "Plan the takes of the pipeline files into BATCH and "
                                         "submit one job array per take and stage");
  submit->add_option("pipelines", a->pipelines, "pipeline.yaml files")->required();
  submit->add_option("--batch", a->batch, "Batch folder (plan, scripts, logs, task records)")
      ->required();
  submit->add_option("--stages", a->stages, "Only these stages, comma-separated");
  submit
      ->add_option("--chunk-frames", a->chunk_frames,
                   "Frames per track/animate/texture task (0: one task per take)")
      ->check(CLI::NonNegativeNumber);
  submit->add_option("--partition", a->partition, "Slurm partition");
  submit->add_option("--cpus-per-task", a->cpus_per_task, "CPUs per task")
      ->check(CLI::PositiveNumber);
  submit->add_option("--local", a->local, "Run here with N workers instead of Slurm")
      ->check(CLI::PositiveNumber);
  submit->add_flag(
      "--force", a->force,
      "Run every task of the selected stages again, done or not (their manifests are removed; "
      "the outputs stay until replaced)");
  submit->callback([a] { Submit(*a); });

  CLI::App* status =
      cmd->add_subcommand("status", "Per take and part: done, pending, running, failed (with why)");
  status->add_option("--batch", a->batch, "Batch folder")->required();
  status->callback([a] { Status(*a); });

  CLI::App* resume =
      cmd->add_subcommand("resume", "Submit again only what is not done and not queued");
  resume->add_option("--batch", a->batch, "Batch folder")->required();
  resume->add_option("--partition", a->partition, "Slurm partition");
  resume->add_option("--cpus-per-task", a->cpus_per_task, "CPUs per task")
      ->check(CLI::PositiveNumber);
  resume->add_option("--local", a->local, "Run here with N workers instead of Slurm")
      ->check(CLI::PositiveNumber);
  resume->callback([a] { Dispatch(*a, LoadPlan(a->batch)); });

  CLI::App* task =
      cmd->add_subcommand("task", "One task of a batch (what a Slurm array task runs)");
  task->add_option("--batch", a->batch, "Batch folder")->required();
  task->add_option("--take", a->take, "Take name")->required();
  task->add_option("--stage", a->stage, "Stage")->required();
  task->add_option("--part", a->part, "Chunk index or 'merge'")->required();
  task->callback([a] { Task(*a); });
}

}  // namespace mvcap
