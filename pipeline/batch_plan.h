#pragma once
/// A batch: every part of every selected stage of every take, as tasks with dependencies, run
/// on this machine by N workers (RunBatchLocally) or submitted to Slurm (slurm_batch.h). A task
/// waits for the parts of its own take it reads (the upstream stage's last part, chunks 0 and
/// k-1 for track chunk k, which continues k-1's track with 0's body, every chunk before a
/// merge); a failed task
/// stops only the later tasks of its own take.

#include <functional>
#include <string>
#include <vector>

#include "pipeline/pipeline_spec.h"
#include "pipeline/stage_plan.h"
#include "pipeline/stage_runner.h"

namespace mvcap {

/// One part of one stage of one take.
struct BatchTask {
  int take = 0;                   ///< index into BatchPlan::takes
  int stage = 0;                  ///< index into BatchPlan::stages[take]
  int part = 0;                   ///< chunk index or kMergePart
  std::vector<int> dependencies;  ///< indices into BatchPlan::tasks, all earlier than this task
};

struct BatchPlan {
  std::vector<TakeSpec> takes;
  std::vector<std::vector<StagePlan>> stages;  ///< per take: its selected stages in order
  std::vector<std::string> take_errors;        ///< per take: why it could not be planned, or ""
  std::vector<BatchTask> tasks;                ///< in an order that respects the dependencies

  /// "take_0 track.chunk001" for messages.
  std::string TaskName(int task) const;
  const StagePlan& PlanOf(const BatchTask& t) const { return stages[t.take][t.stage]; }
};

/// Plans `takes`: only the stages named in `only_stages` when not empty (the others must be done
/// already: their manifests are checked when a part starts). A take that cannot be planned (its
/// take.json unreadable) gets its reason in take_errors and no tasks; the others are planned.
BatchPlan MakeBatchPlan(const std::vector<TakeSpec>& takes,
                        const std::vector<std::string>& only_stages);

/// Removes the manifest of every task of the plan (`--force`): each part then counts as not done
/// and runs again; its outputs stay until the new ones replace them. Returns the manifests
/// removed.
int ForgetDoneTasks(const BatchPlan& plan);

/// What a batch run did.
struct BatchRunSummary {
  int up_to_date = 0, done = 0, failed = 0, skipped = 0;
  std::vector<std::string> failures;  ///< one line per failed task or unplannable take
  double seconds = 0;
  std::string BriefReport() const;
};

struct LocalRunOptions {
  int workers = 1;
  PartRunOptions part;
  /// Called (from the worker threads, serialized) with one line per finished task.
  std::function<void(const std::string&)> on_task;
};

/// Runs the plan's tasks on this machine with `workers` threads (each task's stage runs as a
/// child process). A failed task skips the tasks that depend on it; the others go on.
BatchRunSummary RunBatchLocally(const BatchPlan& plan, const LocalRunOptions& options);

}  // namespace mvcap
