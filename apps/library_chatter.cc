#include "apps/library_chatter.h"

#include <fcntl.h>
#include <unistd.h>

#include <OpenMesh/Core/System/omstream.hh>
#include <deque>
#include <mutex>
#include <opencv2/core/utils/logger.hpp>
#include <regex>
#include <thread>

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
};

constexpr size_t kKeep = 32;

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
