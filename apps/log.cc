#include "apps/log.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "apps/library_chatter.h"

namespace mvcap {

void SetVerbose(bool verbose) {
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::info);
}

Progress::Progress(std::string task, int64_t total)
    : task_(std::move(task)),
      total_(std::max<int64_t>(total, 1)),
      tty_(::isatty(::fileno(TerminalStderr())) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

void Progress::Advance(int64_t n) {
  done_ = std::min(total_, done_ + n);
  Draw(false);
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  Draw(true);
}

void Progress::Draw(bool final_line) {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed_s = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed_s > 0 ? done_ / elapsed_s : 0.0;
  if (tty_) {
    if (!final_line && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * done_ / total_);
    const double eta_s = rate > 0 ? (total_ - done_) / rate : 0.0;
    std::fprintf(TerminalStderr(), "\r%-24s [%s%s] %lld/%lld %.1f/s ETA %.0fs", task_.c_str(),
                 std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(),
                 static_cast<long long>(done_), static_cast<long long>(total_), rate, eta_s);
    if (final_line) std::fputc('\n', TerminalStderr());
    std::fflush(TerminalStderr());
    return;
  }
  const int decile = static_cast<int>(10 * done_ / total_);
  if (final_line || decile > last_decile_) {
    last_decile_ = decile;
    spdlog::info("{}: {}/{} ({:.1f}/s, {:.1f} s)", task_, done_, total_, rate, elapsed_s);
  }
}

}  // namespace mvcap
