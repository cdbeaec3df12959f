#include "apps/library_chatter.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <OpenMesh/Core/System/omstream.hh>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <deque>
#include <exception>
#include <mutex>
#include <opencv2/core/utils/logger.hpp>
#include <regex>
#include <thread>

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(undefined_behavior_sanitizer)
#define MVCAP_UNDER_SANITIZER 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define MVCAP_UNDER_SANITIZER 1
#endif
#ifdef MVCAP_UNDER_SANITIZER
#include <sanitizer/common_interface_defs.h>
#endif

namespace mvcap {
namespace {

struct Capture {
  std::mutex mutex;
  std::deque<std::string> lines;  // the last kKeep complete lines
  std::string partial;
  int saved_fd = -1;  // the terminal's stderr
  std::FILE* terminal = nullptr;
  std::thread reader;
  bool active = false;
  std::atomic<bool> drained{false};  // the reader saw the pipe's end and stopped
  std::atomic<bool> dying{false};    // a crash report is being written
};

constexpr size_t kKeep = 256;  // a sanitizer report is 30-100 lines

Capture& State() {
  static Capture* capture = new Capture();  // never destroyed: used until exit
  return *capture;
}

void Keep(Capture& c, const char* data, size_t n) {
  std::lock_guard<std::mutex> lock(c.mutex);
  for (size_t i = 0; i < n; ++i) {
    if (data[i] == '\n' || data[i] == '\r') {
      if (!c.partial.empty()) c.lines.push_back(std::move(c.partial));
      c.partial.clear();
      while (c.lines.size() > kKeep) c.lines.pop_front();
    } else if (c.partial.size() < 4096) {
      c.partial += data[i];
    }
  }
}

void Drain(int fd) {
  Capture& c = State();
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n > 0) {
      Keep(c, buf, static_cast<size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  ::close(fd);
  c.drained = true;
}

// Writes `text` to `fd` with write(2) only (async-signal-safe).
void WriteRaw(int fd, const char* text, size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, text, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return;
    text += k;
    n -= static_cast<size_t>(k);
  }
}

void WriteRaw(int fd, const char* text) { WriteRaw(fd, text, std::strlen(text)); }

// On a crash: gives descriptor 2 back to the terminal, lets the reader drain what the dying code
// wrote last (a sanitizer report, an assertion, glibc's or libstdc++'s abort message; at most
// 0.5 s), and copies the kept lines to the terminal, so the cause is never swallowed. Uses only
// async-signal-safe calls; the lines are read without the lock once the reader has stopped (or,
// if it never does, at the risk of a torn line: the process is dying either way).
void ReleaseToTerminalWhileDying(const char* why) {
  Capture& c = State();
  if (c.dying.exchange(true) || c.saved_fd < 0) return;
  const bool was_active = c.active;
  c.active = false;
  ::dup2(c.saved_fd, STDERR_FILENO);
  if (!was_active) return;
  for (int i = 0; i < 50 && !c.drained; ++i) {
    const timespec ten_ms{0, 10 * 1000 * 1000};
    ::nanosleep(&ten_ms, nullptr);
  }
  WriteRaw(STDERR_FILENO, "mvcap: the libraries' last output before the crash:\n");
  for (const std::string& line : c.lines) {
    WriteRaw(STDERR_FILENO, line.data(), line.size());
    WriteRaw(STDERR_FILENO, "\n");
  }
  if (!c.partial.empty()) {
    WriteRaw(STDERR_FILENO, c.partial.data(), c.partial.size());
    WriteRaw(STDERR_FILENO, "\n");
  }
  WriteRaw(STDERR_FILENO, "mvcap: error: internal error: ");
  WriteRaw(STDERR_FILENO, why);
  WriteRaw(STDERR_FILENO, " (please report it, with the lines above)\n");
}

#ifdef MVCAP_UNDER_SANITIZER
// The sanitizers handle SIGSEGV, SIGBUS and SIGFPE themselves (their report is the better one)
// and call the death callback before they exit; only SIGABRT is left to us.
constexpr int kFatalSignals[] = {SIGABRT};
#else
constexpr int kFatalSignals[] = {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL};
#endif

void OnFatalSignal(int sig) {
  ReleaseToTerminalWhileDying(sig == SIGABRT   ? "aborted (SIGABRT)"
                              : sig == SIGSEGV ? "invalid memory access (SIGSEGV)"
                              : sig == SIGBUS  ? "bus error (SIGBUS)"
                              : sig == SIGFPE  ? "arithmetic exception (SIGFPE)"
                                               : "illegal instruction (SIGILL)");
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// An uncaught exception (in any thread) or a destroyed joinable std::thread: the exception's
// text, if there is one, is the reason; then abort as the default handler does.
[[noreturn]] void OnTerminate() {
  std::string why = "terminate called";
  if (const std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      why = std::string("uncaught exception: ") + x.what();
    } catch (...) {
      why = "uncaught exception of an unknown type";
    }
  }
  ReleaseToTerminalWhileDying(why.c_str());
  std::abort();
}

void InstallCrashHandlers() {
  struct sigaction sa {};
  sa.sa_handler = OnFatalSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  for (int sig : kFatalSignals) ::sigaction(sig, &sa, nullptr);
  std::set_terminate(OnTerminate);
#ifdef MVCAP_UNDER_SANITIZER
  __sanitizer_set_death_callback([] { ReleaseToTerminalWhileDying("sanitizer report"); });
#endif
}

}  // namespace

void BeginLibraryChatterCapture() {
  Capture& c = State();
  if (c.active) return;
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  omerr().disable();
  omlog().disable();
  omout().disable();
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return;
  std::fflush(stderr);
  c.saved_fd = ::fcntl(STDERR_FILENO, F_DUPFD_CLOEXEC, 3);
  if (c.saved_fd < 0 || ::dup2(fds[1], STDERR_FILENO) < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return;
  }
  ::close(fds[1]);  // descriptor 2 is now the only write end (child processes inherit it)
  c.terminal = ::fdopen(::fcntl(c.saved_fd, F_DUPFD_CLOEXEC, 3), "w");
  if (c.terminal) std::setvbuf(c.terminal, nullptr, _IONBF, 0);
  c.reader = std::thread(Drain, fds[0]);
  c.active = true;
  InstallCrashHandlers();
}

void EndLibraryChatterCapture() {
  Capture& c = State();
  if (!c.active) return;
  c.active = false;
  std::fflush(stderr);
  ::dup2(c.saved_fd, STDERR_FILENO);  // closes the pipe's write end: the reader sees EOF
  if (c.reader.joinable()) c.reader.join();
  std::lock_guard<std::mutex> lock(c.mutex);
  if (!c.partial.empty()) c.lines.push_back(std::move(c.partial));
  c.partial.clear();
}

std::FILE* TerminalStderr() {
  Capture& c = State();
  return c.active && c.terminal ? c.terminal : stderr;
}

std::string LastLibraryMessage() {
  Capture& c = State();
  std::lock_guard<std::mutex> lock(c.mutex);
  for (auto it = c.lines.rbegin(); it != c.lines.rend(); ++it) {
    std::string line = std::regex_replace(*it, std::regex(R"( @ 0x[0-9a-fA-F]+)"), "");
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    line = line.substr(first);
    if (line.size() > 200) line = line.substr(0, 197) + "...";
    return line;
  }
  return "";
}

}  // namespace mvcap
