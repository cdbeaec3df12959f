#include "pipeline/slurm_batch.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "pipeline/manifest.h"
#include "pipeline/subprocess.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// Runs a shell command line and returns its stdout; `status` gets the exit status.
std::string Capture(const std::string& command, int* status) {
  std::string out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) {
    *status = -1;
    return out;
  }
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  const int rc = ::pclose(pipe);
  *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return out;
}

bool WriteJsonAtomically(const fs::path& path, const nlohmann::json& j, std::string* error) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  return WriteFileAtomic(path.string(), j.dump(1) + "\n", error);
}

nlohmann::json ReadJsonOr(const fs::path& path, nlohmann::json fallback) {
  std::ifstream in(path);
  if (!in) return fallback;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  return j.is_discarded() ? fallback : j;
}

std::string TaskKey(const BatchPlan& plan, const BatchTask& t) {
  return plan.takes[t.take].name + "." + PartName(plan.PlanOf(t).stage, t.part);
}

fs::path StatePath(const std::string& batch_dir, const std::string& key) {
  return fs::path(batch_dir) / "state" / (key + ".json");
}

/// Pending and running array tasks in the queue: "1234_2" -> (state, reason).
std::map<std::string, std::pair<std::string, std::string>> QueuedTasks() {
  std::map<std::string, std::pair<std::string, std::string>> queued;
  int status = 0;
  const std::string out = Capture("squeue -h -r -o '%i|%T|%r'", &status);
  if (status != 0) return queued;
  std::stringstream ss(out);
  std::string line;
  while (std::getline(ss, line)) {
    std::stringstream ls(line);
    std::string id, state, reason;
    std::getline(ls, id, '|');
    std::getline(ls, state, '|');
    std::getline(ls, reason);
    if (!id.empty()) queued[id] = {state, reason};
  }
  return queued;
}

/// The fields of one line of `scontrol -o show job` ("JobState" -> "CANCELLED", ...).
std::map<std::string, std::string> RecordFields(const std::string& line) {
  std::map<std::string, std::string> fields;
  std::stringstream ss(line);
  std::string field;
  while (ss >> field) {
    const size_t eq = field.find('=');
    if (eq != std::string::npos) fields[field.substr(0, eq)] = field.substr(eq + 1);
  }
  return fields;
}

/// The controller's record of an array task "JOB_INDEX" (kept MinJobAge seconds after it ends):
/// its own record, or the array's record when the task never left the pending array (cancelled
/// while it waited); empty when the controller has none.
std::map<std::string, std::string> JobRecord(const std::string& ref) {
  int status = 0;
  const std::string job = ref.substr(0, ref.find('_'));
  const std::string index = ref.find('_') == std::string::npos ? "" : ref.substr(ref.find('_') + 1);
  const std::string out = Capture("scontrol -o show job " + Quote(job), &status);
  if (status != 0) return {};
  std::stringstream ss(out);
  std::string line;
  std::map<std::string, std::string> fallback;
  while (std::getline(ss, line)) {
    const auto fields = RecordFields(line);
    if (!fields.count("JobState")) continue;
    if (fields.count("ArrayTaskId") && fields.at("ArrayTaskId") == index) return fields;
    const std::string task = fields.count("ArrayTaskId") ? fields.at("ArrayTaskId") : "";
    const bool whole_array = task.find_first_of("-,[") != std::string::npos || task == "4294967294";
    if (fallback.empty() && whole_array) fallback = fields;
  }
  return fallback;
}

std::string WriteScript(const std::string& batch_dir, const TakeSpec& take,
                        const std::string& stage, bool merge, const std::string& exe) {
  const fs::path dir = fs::path(batch_dir) / "scripts";
  fs::create_directories(dir);
  const std::string name = take.name + "." + stage + (merge ? ".merge" : "");
  const fs::path path = dir / (name + ".sbatch");
  const std::string state_dir = (fs::path(batch_dir) / "state").string();
  std::ofstream s(path);
  s << "#!/bin/bash\n"
    << "# mvcap batch task: take " << take.name << ", stage " << stage
    << (merge ? " (merge of its chunks)" : "") << "; the array index is the chunk.\n"
    << "part=" << (merge ? std::string("merge") : std::string("$SLURM_ARRAY_TASK_ID")) << "\n"
    << Quote(exe) << " batch task --batch " << Quote(batch_dir) << " --take " << Quote(take.name)
    << " --stage " << stage << " --part \"$part\"\n"
    << "rc=$?\n"
    << "if [ $rc -gt 128 ]; then\n"
    << "  part_name=" << stage
    << "$( [ \"$part\" = merge ] && echo .merge || printf '.chunk%03d' \"$part\")\n"
    << "  mkdir -p " << Quote(state_dir) << "\n"
    << "  printf '{\"exit\": %d, \"message\": \"killed by signal %d\"}\\n' $rc $((rc - 128)) > "
    << Quote(state_dir) << "/" << Quote(take.name) << ".${part_name}.json\n"
    << "  echo \"mvcap: error: task killed by signal $((rc - 128))\"\n"
    << "fi\n"
    << "exit $rc\n";
  s.close();
  fs::permissions(path, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
  return path.string();
}

}  // namespace

bool WriteBatchFolder(const std::string& batch_dir, const std::vector<TakeSpec>& takes,
                      const std::vector<std::string>& only_stages, std::string* error) {
  nlohmann::json list = nlohmann::json::array();
  for (const TakeSpec& t : takes) list.push_back(TakeSpecToJson(t));
  return WriteJsonAtomically(
      fs::path(batch_dir) / "plan.json",
      {{"format", "mvcap-batch-plan"}, {"version", 1}, {"takes", list}, {"stages", only_stages}},
      error);
}

bool ReadBatchFolder(const std::string& batch_dir, std::vector<TakeSpec>* takes,
                     std::vector<std::string>* only_stages, std::string* error) {
  const fs::path path = fs::path(batch_dir) / "plan.json";
  const nlohmann::json j = ReadJsonOr(path, nullptr);
  if (j.is_null() || j.value("format", "") != "mvcap-batch-plan") {
    *error = path.string() + ": missing or not a batch plan (run mvcap batch submit first)";
    return false;
  }
  try {
    takes->clear();
    for (const nlohmann::json& t : j.at("takes")) takes->push_back(TakeSpecFromJson(t));
    *only_stages = j.at("stages").get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    *error = path.string() + ": broken batch plan (" + e.what() + ")";
    return false;
  }
  return true;
}

PartResult RunBatchTask(const std::string& batch_dir, const std::string& take_name,
                        const std::string& stage, int part, const PartRunOptions& options) {
  PartResult result;
  std::vector<TakeSpec> takes;
  std::vector<std::string> only;
  std::string error;
  if (!ReadBatchFolder(batch_dir, &takes, &only, &error)) {
    result.message = error;
    return result;
  }
  const TakeSpec* take = nullptr;
  for (const TakeSpec& t : takes)
    if (t.name == take_name) take = &t;
  std::vector<StagePlan> plans;
  const StagePlan* plan = nullptr;
  if (!take) {
    result.message = batch_dir + ": no take named " + take_name;
  } else if (!PlanTake(*take, &plans, &error)) {
    result.message = "take " + take_name + ": " + error;
  } else {
    for (const StagePlan& p : plans)
      if (p.stage == stage) plan = &p;
    if (!plan) result.message = "take " + take_name + " has no stage " + stage;
  }
  if (plan && part != kMergePart && (part < 0 || part >= static_cast<int>(plan->chunks.size())))
    result.message = "take " + take_name + ": " + stage + " has no chunk " + std::to_string(part);
  else if (plan)
    result = RunPart(*take, *plan, part, options);
  const std::string key = take_name + "." + PartName(stage, part);
  WriteJsonAtomically(StatePath(batch_dir, key),
                      {{"exit", result.outcome == PartOutcome::kFailed ? 1 : 0},
                       {"message", result.message},
                       {"finished", UtcNow()},
                       {"seconds", result.seconds}},
                      &error);
  return result;
}

std::vector<bool> DoneTasks(const BatchPlan& plan) {
  std::vector<bool> done(plan.tasks.size(), false);
  for (size_t i = 0; i < plan.tasks.size(); ++i) {
    const BatchTask& t = plan.tasks[i];
    bool deps_done = true;
    for (int d : t.dependencies) deps_done = deps_done && done[d];
    std::string why;
    done[i] = deps_done && PartUpToDate(plan.takes[t.take], plan.PlanOf(t), t.part, &why);
  }
  return done;
}

std::string SubmitSummary::BriefReport() const {
  std::ostringstream s;
  s << "submitted " << tasks << " tasks in " << jobs << " job arrays; " << done << " tasks done, "
    << active << " already queued";
  if (!take_errors.empty()) s << "; " << take_errors.size() << " takes not planned";
  return s.str();
}

bool SubmitBatchToSlurm(const std::string& batch_dir, const BatchPlan& plan,
                        const SlurmOptions& options, SubmitSummary* summary, std::string* error) {
  *summary = SubmitSummary{};
  int status = 0;
  Capture("command -v sbatch", &status);
  if (status != 0) {
    *error =
        "sbatch not found: install Slurm's client (Debian: slurm-client) or run with --local N";
    return false;
  }
  for (size_t t = 0; t < plan.takes.size(); ++t)
    if (!plan.take_errors[t].empty())
      summary->take_errors.push_back("take " + plan.takes[t].name + ": " + plan.take_errors[t]);
  const std::string exe = options.mvcap_exe.empty() ? SelfExecutable() : options.mvcap_exe;
  const fs::path jobs_path = fs::path(batch_dir) / "jobs.json";
  nlohmann::json jobs = ReadJsonOr(jobs_path, nlohmann::json::object());
  const auto queued = QueuedTasks();
  const std::vector<bool> done = DoneTasks(plan);
  std::vector<std::string> provider(plan.tasks.size());  // the array task that makes each task
  // Groups of tasks submitted as one array: (take, stage, kind) in order of first appearance.
  std::vector<std::vector<int>> groups;
  std::map<std::string, int> group_of;
  for (size_t i = 0; i < plan.tasks.size(); ++i) {
    const BatchTask& t = plan.tasks[i];
    const std::string key = TaskKey(plan, t);
    if (done[i]) {
      ++summary->done;
      continue;
    }
    const std::string ref = jobs.value(key, nlohmann::json::object()).value("job", "");
    if (!ref.empty() && queued.count(ref)) {
      provider[i] = ref;
      ++summary->active;
      continue;
    }
    const StagePlan& sp = plan.PlanOf(t);
    // Chained chunks wait for each other: one array each.
    const std::string kind = t.part == kMergePart
                                 ? "merge"
                                 : (sp.chained_chunks ? PartName(sp.stage, t.part) : "chunks");
    const std::string gkey = plan.takes[t.take].name + "/" + sp.stage + "/" + kind;
    if (!group_of.count(gkey)) {
      group_of[gkey] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[group_of[gkey]].push_back(static_cast<int>(i));
  }
  for (const std::vector<int>& group : groups) {
    const BatchTask& first = plan.tasks[group.front()];
    const TakeSpec& take = plan.takes[first.take];
    const StagePlan& sp = plan.PlanOf(first);
    const bool merge = first.part == kMergePart;
    std::string indices, deps;
    for (int i : group) {
      indices += (indices.empty() ? "" : ",") + std::to_string(merge ? 0 : plan.tasks[i].part);
      for (int d : plan.tasks[i].dependencies)
        if (!done[d] && !provider[d].empty() &&
            deps.find(":" + provider[d] + ":") == std::string::npos)
          deps += ":" + provider[d] + ":";
    }
    std::string dependency;
    for (size_t p = 0; p < deps.size();) {  // ":a::b:" -> "a:b"
      const size_t q = deps.find(':', p + 1);
      dependency += (dependency.empty() ? "" : ":") + deps.substr(p + 1, q - p - 1);
      p = q + 1;
    }
    const std::string script = WriteScript(batch_dir, take, sp.stage, merge, exe);
    const std::string log =
        (fs::path(batch_dir) / "logs" /
         (take.name + "." + sp.stage + (merge ? ".merge" : ".%a") + ".slurm.log"))
            .string();
    fs::create_directories(fs::path(batch_dir) / "logs");
    std::string command =
        "sbatch --parsable --job-name=" + Quote("mvcap." + take.name + "." + sp.stage) +
        " --array=" + indices + " --output=" + Quote(log) +
        " --cpus-per-task=" + std::to_string(options.cpus_per_task) + " --kill-on-invalid-dep=yes";
    if (!options.partition.empty()) command += " --partition=" + Quote(options.partition);
    if (!dependency.empty()) command += " --dependency=afterok:" + dependency;
    for (const std::string& a : options.sbatch_args) command += " " + Quote(a);
    command += " " + Quote(script);
    const std::string out = Capture(command, &status);
    const std::string job_id = out.substr(0, out.find_first_of(";\n"));
    if (status != 0 || job_id.empty() ||
        job_id.find_first_not_of("0123456789") != std::string::npos) {
      *error = "sbatch refused take " + take.name + " " + sp.stage + ": " +
               out.substr(0, out.find('\n'));
      WriteJsonAtomically(jobs_path, jobs, error);
      return false;
    }
    ++summary->jobs;
    for (int i : group) {
      const BatchTask& t = plan.tasks[i];
      provider[i] = job_id + "_" + std::to_string(merge ? 0 : t.part);
      const std::string key = TaskKey(plan, t);
      jobs[key] = {{"job", provider[i]}, {"submitted", UtcNow()}};
      std::error_code ec;
      fs::remove(StatePath(batch_dir, key), ec);
      ++summary->tasks;
    }
  }
  return WriteJsonAtomically(jobs_path, jobs, error);
}

const char* TaskStateName(TaskState state) {
  switch (state) {
    case TaskState::kDone:
      return "done";
    case TaskState::kPending:
      return "pending";
    case TaskState::kRunning:
      return "running";
    case TaskState::kFailed:
      return "failed";
    case TaskState::kNotRun:
      return "not run";
  }
  return "";
}

std::vector<TaskStatus> BatchStatus(const std::string& batch_dir, const BatchPlan& plan) {
  std::vector<TaskStatus> lines;
  for (size_t t = 0; t < plan.takes.size(); ++t)
    if (!plan.take_errors[t].empty())
      lines.push_back({plan.takes[t].name, "(plan)", TaskState::kFailed, "", plan.take_errors[t]});
  const nlohmann::json jobs =
      ReadJsonOr(fs::path(batch_dir) / "jobs.json", nlohmann::json::object());
  int status = 0;
  Capture("command -v squeue", &status);
  const bool slurm = status == 0;
  const auto queued =
      slurm ? QueuedTasks() : std::map<std::string, std::pair<std::string, std::string>>{};
  const std::vector<bool> done = DoneTasks(plan);
  for (size_t i = 0; i < plan.tasks.size(); ++i) {
    const BatchTask& t = plan.tasks[i];
    const TakeSpec& take = plan.takes[t.take];
    const StagePlan& sp = plan.PlanOf(t);
    TaskStatus s{take.name, sp.chunked() ? PartName(sp.stage, t.part) : sp.stage,
                 TaskState::kNotRun, "", ""};
    const std::string key = TaskKey(plan, t);
    s.job = jobs.value(key, nlohmann::json::object()).value("job", "");
    if (done[i]) {
      s.state = TaskState::kDone;
      StageManifest m;
      std::string e;
      if (ReadManifest(PartManifestPath(take, sp, t.part), &m, &e))
        s.detail = std::to_string(m.seconds) + " s";
      lines.push_back(s);
      continue;
    }
    if (!s.job.empty() && queued.count(s.job)) {
      const auto& [state, reason] = queued.at(s.job);
      s.state =
          state == "RUNNING" || state == "COMPLETING" ? TaskState::kRunning : TaskState::kPending;
      s.detail = state + (reason.empty() || reason == "None" ? "" : " (" + reason + ")");
      lines.push_back(s);
      continue;
    }
    const nlohmann::json record = ReadJsonOr(StatePath(batch_dir, key), nullptr);
    std::string slurm_state;
    if (slurm && !s.job.empty()) {
      const auto fields = JobRecord(s.job);
      if (fields.count("JobState"))
        slurm_state =
            fields.at("JobState") + (fields.count("Reason") && fields.at("Reason") != "None"
                                         ? " (" + fields.at("Reason") + ")"
                                         : "");
    }
    const std::string log =
        s.job.empty()
            ? PartLogPath(take, sp, t.part)
            : (fs::path(batch_dir) / "logs" /
               (take.name + "." + sp.stage +
                (t.part == kMergePart ? ".merge" : "." + std::to_string(t.part)) + ".slurm.log"))
                  .string();
    std::string last = LastLogLine(log);
    if (last.empty() || last.rfind("==", 0) == 0) last = LastLogLine(PartLogPath(take, sp, t.part));
    const bool record_failed = !record.is_null() && record.value("exit", 0) != 0;
    const bool record_ok = !record.is_null() && record.value("exit", 0) == 0;
    if (record_failed) {
      s.state = TaskState::kFailed;
      s.detail = (slurm_state.empty() ? "" : slurm_state + ": ") + record.value("message", "");
    } else if (slurm_state.find("DependencyNeverSatisfied") != std::string::npos) {
      s.state = TaskState::kFailed;
      s.detail = "CANCELLED: a task it needs failed";
    } else if (!s.job.empty() && !record_ok) {
      // Submitted, not queued, no exit record: cancelled or killed before it could write one.
      s.state = TaskState::kFailed;
      s.detail = (slurm_state.empty() ? "no exit record (cancelled or lost)" : slurm_state) +
                 (last.empty() ? "" : ": " + last);
    } else {
      s.detail = record_ok ? "outdated: an input or upstream stage changed since it ran"
                           : (last.empty() ? "not run" : "not done: " + last);
    }
    lines.push_back(s);
  }
  return lines;
}

}  // namespace mvcap
