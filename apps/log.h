#pragma once
/// Terminal output of the mvcap command: spdlog log lines, and progress that is a bar on a
/// terminal and plain log lines otherwise (pipes, CI, cluster batch jobs).

#include <chrono>
#include <cstdint>
#include <string>

namespace mvcap {

/// Turns debug log lines on or off.
void SetVerbose(bool verbose);

/// Progress over `total` steps of a named task. On a terminal (stderr is a tty) it redraws one
/// line with a bar, rate and ETA; otherwise it logs a line at every 10% and at the end.
class Progress {
 public:
  Progress(std::string task, int64_t total);
  ~Progress();
  /// Marks `n` more steps done.
  void Advance(int64_t n = 1);
  /// Ends the bar (called by the destructor too).
  void Finish();

 private:
  void Draw(bool final_line);
  std::string task_;
  int64_t total_ = 0;
  int64_t done_ = 0;
  int last_decile_ = -1;
  bool tty_ = false;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace mvcap
