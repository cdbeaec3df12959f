#include "pipeline/batch_plan.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/clock.h"

namespace mvcap {

std::string BatchPlan::TaskName(int task) const {
  const BatchTask& t = tasks.at(task);
  const StagePlan& p = PlanOf(t);
  return takes[t.take].name + " " + (p.chunked() ? PartName(p.stage, t.part) : p.stage);
}

BatchPlan MakeBatchPlan(const std::vector<TakeSpec>& takes,
                        const std::vector<std::string>& only_stages) {
  BatchPlan plan;
  plan.takes = takes;
  plan.stages.resize(takes.size());
  plan.take_errors.resize(takes.size());
  for (size_t t = 0; t < takes.size(); ++t) {
    std::vector<StagePlan> all;
    if (!PlanTake(takes[t], &all, &plan.take_errors[t])) continue;
    for (const StagePlan& s : all)
      if (only_stages.empty() ||
          std::count(only_stages.begin(), only_stages.end(), PipelineStageOf(s.stage)))
        plan.stages[t].push_back(s);
    std::map<std::string, int> last_task_of_stage;  // stage -> task producing OUT/<stage>/
    for (size_t s = 0; s < plan.stages[t].size(); ++s) {
      const StagePlan& sp = plan.stages[t][s];
      std::map<int, int> task_of_part;
      for (int part : sp.Parts()) {
        BatchTask task{static_cast<int>(t), static_cast<int>(s), part, {}};
        for (const std::string& up : sp.upstream)
          if (last_task_of_stage.count(up)) task.dependencies.push_back(last_task_of_stage[up]);
        for (int dep : sp.PartDependencies(part)) task.dependencies.push_back(task_of_part.at(dep));
        task_of_part[part] = static_cast<int>(plan.tasks.size());
        plan.tasks.push_back(task);
      }
      last_task_of_stage[sp.stage] = static_cast<int>(plan.tasks.size()) - 1;
    }
  }
  return plan;
}

int ForgetDoneTasks(const BatchPlan& plan) {
  int removed = 0;
  for (const BatchTask& t : plan.tasks) {
    std::error_code ec;
    removed +=
        std::filesystem::remove(PartManifestPath(plan.takes[t.take], plan.PlanOf(t), t.part), ec)
            ? 1
            : 0;
  }
  return removed;
}

std::string BatchRunSummary::BriefReport() const {
  std::ostringstream s;
  s << done << " tasks run, " << up_to_date << " up to date, " << failed << " failed, " << skipped
    << " skipped (a task they need failed) in " << seconds << " s";
  return s.str();
}

BatchRunSummary RunBatchLocally(const BatchPlan& plan, const LocalRunOptions& options) {
  enum class State { kWaiting, kRunning, kOk, kFailed };
  const auto start = SteadyClock::now();
  BatchRunSummary summary;
  for (size_t t = 0; t < plan.takes.size(); ++t)
    if (!plan.take_errors[t].empty()) {
      ++summary.failed;
      summary.failures.push_back("take " + plan.takes[t].name + ": " + plan.take_errors[t]);
    }
  std::vector<State> state(plan.tasks.size(), State::kWaiting);
  std::mutex mutex;
  std::condition_variable changed;
  const auto report = [&](const std::string& line) {
    if (options.on_task) options.on_task(line);
  };
  // Marks waiting tasks whose dependency failed as skipped, repeatedly (a skip skips further).
  const auto propagate_failures = [&] {
    for (size_t i = 0; i < plan.tasks.size(); ++i) {
      if (state[i] != State::kWaiting) continue;
      for (int d : plan.tasks[i].dependencies)
        if (state[d] == State::kFailed) {
          state[i] = State::kFailed;
          ++summary.skipped;
          report(plan.TaskName(static_cast<int>(i)) + ": skipped (" + plan.TaskName(d) +
                 " failed)");
          break;
        }
    }
  };
  const auto next_ready = [&]() -> int {
    for (size_t i = 0; i < plan.tasks.size(); ++i) {
      if (state[i] != State::kWaiting) continue;
      bool ready = true;
      for (int d : plan.tasks[i].dependencies) ready = ready && state[d] == State::kOk;
      if (ready) return static_cast<int>(i);
    }
    return -1;
  };
  const auto worker = [&] {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      propagate_failures();
      const int i = next_ready();
      if (i < 0) {
        const bool any_running = std::count(state.begin(), state.end(), State::kRunning) > 0;
        const bool any_waiting = std::count(state.begin(), state.end(), State::kWaiting) > 0;
        if (!any_running || !any_waiting) return;
        changed.wait(lock);
        continue;
      }
      state[i] = State::kRunning;
      lock.unlock();
      const BatchTask& task = plan.tasks[i];
      const PartResult r =
          RunPart(plan.takes[task.take], plan.PlanOf(task), task.part, options.part);
      lock.lock();
      state[i] = r.outcome == PartOutcome::kFailed ? State::kFailed : State::kOk;
      if (r.outcome == PartOutcome::kUpToDate) ++summary.up_to_date;
      if (r.outcome == PartOutcome::kDone) ++summary.done;
      if (r.outcome == PartOutcome::kFailed) {
        ++summary.failed;
        summary.failures.push_back(r.message);
      }
      report(plan.TaskName(i) + ": " + r.BriefReport());
      changed.notify_all();
    }
  };
  std::vector<std::thread> threads;
  for (int w = 0; w < std::max(1, options.workers); ++w) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  summary.seconds = Seconds(start);
  return summary;
}

}  // namespace mvcap
