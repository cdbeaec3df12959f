#pragma once
/// Running one mvcap stage as a child process (the same program with a stage subcommand), its
/// output appended to a log file. The child is killed when the parent dies (PR_SET_PDEATHSIG), so
/// a pipeline or cluster task killed halfway leaves no stage running on.

#include <string>
#include <vector>

namespace mvcap {

/// How a child process ended.
struct SubprocessResult {
  int exit_code = -1;  ///< the exit status, or -1 when killed by a signal
  int signal = 0;      ///< the signal that killed it (0: it exited)
  double seconds = 0;  ///< wall time
  /// "exit status N", "killed by signal N (NAME)" or "" on success.
  std::string Describe() const;
  bool ok() const { return exit_code == 0; }
};

/// Runs argv[0] (a path, not searched in PATH) with argv, stdin from /dev/null, stdout and stderr
/// appended to `log_path` (created with its folder). False with `error` when it cannot start (the
/// result then says nothing); true otherwise, whatever the child's status.
bool RunSubprocess(const std::vector<std::string>& argv, const std::string& log_path,
                   SubprocessResult* result, std::string* error);

/// The last non-empty line of a text file ("" when absent or empty); reads at most its last 64 KiB.
std::string LastLogLine(const std::string& path);

/// The path of the running program (/proc/self/exe).
std::string SelfExecutable();

}  // namespace mvcap
