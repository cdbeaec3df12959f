#pragma once
// Runs the mvcap binary (MVCAP_BINARY, a compile definition of the test) or any shell command
// with stdout and stderr together, for the tests of the command's messages, exit codes and
// outputs (tests/apps, tests/pipeline).

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace mvcap_test {

struct Result {
  int status = -1;     ///< exit status, -1 when killed by a signal
  std::string output;  ///< stdout and stderr, interleaved
};

/// Runs `<command> 2>&1` through the shell to the end.
inline Result Shell(const std::string& command) {
  Result r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  char buf[4096];
  size_t n;
  while (p && (n = std::fread(buf, 1, sizeof(buf), p)) > 0) r.output.append(buf, n);
  const int s = p ? pclose(p) : -1;
  r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  return r;
}

/// Runs `mvcap <args> 2>&1` (args as one shell string) to the end.
inline Result Mvcap(const std::string& args) {
  return Shell(std::string("'") + MVCAP_BINARY + "' " + args);
}

/// The last line of `text`, trailing newlines dropped.
inline std::string LastLine(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const size_t pos = t.rfind('\n');
  return pos == std::string::npos ? t : t.substr(pos + 1);
}

}  // namespace mvcap_test
