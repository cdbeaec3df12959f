#pragma once
/// A batch folder and its Slurm side: the plan the tasks read, one sbatch job array per take and
/// stage (one array task per chunk; a merge or an unchunked stage is an array of one), afterok
/// dependencies on exactly the array tasks a task needs, `--kill-on-invalid-dep=yes` so a failed
/// task cancels only the later tasks of its own take, one log per task, and the status of every
/// task from its manifest, the queue (squeue), the controller's job records (scontrol) and the
/// task's own exit record.
///
///     BATCH/plan.json                       the takes (pipeline_spec.h) and selected stages
///     BATCH/jobs.json                       per task its latest Slurm array task ("1234_2")
///     BATCH/scripts/<take>.<stage>[.merge].sbatch
///     BATCH/logs/<take>.<stage>.<array index>[.merge].slurm.log
///     BATCH/state/<take>.<part>.json        a task's exit record (absent while it runs, and
///                                           when it was killed before it could write one)

#include <string>
#include <vector>

#include "pipeline/batch_plan.h"

namespace mvcap {

/// Writes BATCH/plan.json (creating BATCH). False with `error` on failure.
bool WriteBatchFolder(const std::string& batch_dir, const std::vector<TakeSpec>& takes,
                      const std::vector<std::string>& only_stages, std::string* error);

/// Reads BATCH/plan.json. False with `error` naming the file when absent or malformed.
bool ReadBatchFolder(const std::string& batch_dir, std::vector<TakeSpec>* takes,
                     std::vector<std::string>* only_stages, std::string* error);

/// Runs one task as a cluster task does: RunPart on the take named `take` (stage `stage`, part
/// `part`, kMergePart for the merge) of BATCH/plan.json, and writes its exit record.
PartResult RunBatchTask(const std::string& batch_dir, const std::string& take,
                        const std::string& stage, int part, const PartRunOptions& options);

/// Tasks that are done: up to date and every task they depend on done (a task whose upstream is
/// about to be redone is not done, whatever its manifest says).
std::vector<bool> DoneTasks(const BatchPlan& plan);

struct SlurmOptions {
  std::string partition;  ///< --partition, "" for the cluster's default
  std::string mvcap_exe;  ///< the mvcap the tasks run (default: this program)
  int cpus_per_task = 1;
  std::vector<std::string> sbatch_args;  ///< further sbatch options
};

struct SubmitSummary {
  int jobs = 0, tasks = 0;   ///< arrays and array tasks submitted now
  int done = 0, active = 0;  ///< tasks skipped as done, or pending/running from before
  std::vector<std::string> take_errors;
  std::string BriefReport() const;
};

/// Submits every task of the plan that is neither done nor pending/running in the queue, with
/// afterok dependencies on the tasks it needs that are not done (queued ones included), and
/// records them in BATCH/jobs.json. False with `error` when sbatch is missing or refuses a job
/// (jobs submitted before it stay recorded).
bool SubmitBatchToSlurm(const std::string& batch_dir, const BatchPlan& plan,
                        const SlurmOptions& options, SubmitSummary* summary, std::string* error);

enum class TaskState { kDone, kPending, kRunning, kFailed, kNotRun };

/// One task's status line.
struct TaskStatus {
  std::string take, part;
  TaskState state = TaskState::kNotRun;
  std::string job;     ///< its Slurm array task ("1234_2"), or ""
  std::string detail;  ///< pending reason, the Slurm state and the log's last line, ...
};

/// The status of every task of the plan (and one failed line per take that could not be planned).
std::vector<TaskStatus> BatchStatus(const std::string& batch_dir, const BatchPlan& plan);

/// "done", "pending", "running", "failed", "not run".
const char* TaskStateName(TaskState state);

}  // namespace mvcap
