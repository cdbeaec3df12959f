#include "pipeline/subprocess.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/clock.h"

namespace fs = std::filesystem;

namespace mvcap {

std::string SubprocessResult::Describe() const {
  if (signal != 0)
    return "killed by signal " + std::to_string(signal) + " (" + strsignal(signal) + ")";
  if (exit_code != 0) return "exit status " + std::to_string(exit_code);
  return "";
}

bool RunSubprocess(const std::vector<std::string>& argv, const std::string& log_path,
                   SubprocessResult* result, std::string* error) {
  if (argv.empty()) throw std::invalid_argument("RunSubprocess: empty argv");
  std::error_code ec;
  fs::create_directories(fs::path(log_path).parent_path(), ec);
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    *error = log_path + ": cannot open the log (" + std::strerror(errno) + ")";
    return false;
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const auto start = SteadyClock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    *error = "cannot fork (" + std::string(std::strerror(errno)) + ")";
    return false;
  }
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::execv(args[0], args.data());
    const std::string message =
        "mvcap: error: cannot run " + argv[0] + " (" + std::strerror(errno) + ")\n";
    (void)!::write(2, message.data(), message.size());
    ::_exit(127);
  }
  ::close(log_fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      *error = "waitpid failed (" + std::string(std::strerror(errno)) + ")";
      return false;
    }
  }
  result->seconds = Seconds(start);
  result->exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result->signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return true;
}

std::string LastLogLine(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 65536);
  in.seekg(from);
  std::string text(static_cast<size_t>(size - from), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  size_t end = text.find_last_not_of("\r\n \t");
  if (end == std::string::npos) return "";
  const size_t begin = text.find_last_of('\n', end);
  std::string line = text.substr(begin == std::string::npos ? 0 : begin + 1,
                                 end + 1 - (begin == std::string::npos ? 0 : begin + 1));
  // A progress bar redraws with '\r': keep what was drawn last.
  const size_t cr = line.find_last_of('\r');
  return cr == std::string::npos ? line : line.substr(cr + 1);
}

std::string SelfExecutable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

}  // namespace mvcap
