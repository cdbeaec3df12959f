#include "tests/support/fake_gv_camera.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

extern char** environ;

namespace mvcap {
namespace {

bool ParseLoopback(const std::string& address, in_addr* out) {
  if (inet_pton(AF_INET, address.c_str(), out) != 1) return false;
  return (ntohl(out->s_addr) >> 24) == 127;
}

// True when an interface has exactly this address (bind() is not enough: Linux lets a socket
// bind any 127/8 address through 127.0.0.1/8, but the fake camera looks for an interface).
bool Assigned(const in_addr& address) {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return false;
  bool found = false;
  for (ifaddrs* a = list; a && !found; a = a->ifa_next)
    if (a->ifa_addr && a->ifa_addr->sa_family == AF_INET &&
        reinterpret_cast<sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr == address.s_addr)
      found = true;
  freeifaddrs(list);
  return found;
}

// True when /proc/net/udp lists a socket bound to address:port.
bool UdpBound(const in_addr& address, int port) {
  std::ifstream in("/proc/net/udp");
  char wanted[32];
  std::snprintf(wanted, sizeof(wanted), "%08X:%04X", address.s_addr, port);
  std::string line;
  while (std::getline(in, line))
    if (line.find(wanted) != std::string::npos) return true;
  return false;
}

int Run(const std::vector<std::string>& argv, pid_t* pid_out, bool wait) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  if (pid_out) *pid_out = pid;
  if (!wait) return 0;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

void FakeGvCameraOptions::Check() const {
  in_addr a;
  if (!ParseLoopback(address, &a))
    throw std::invalid_argument("FakeGvCameraOptions: address must be in 127.0.0.0/8: " + address);
  if (serial.empty()) throw std::invalid_argument("FakeGvCameraOptions: empty serial");
  if (lost_packets_per_thousand < 0 || lost_packets_per_thousand > 1000)
    throw std::invalid_argument("FakeGvCameraOptions: lost_packets_per_thousand not in 0..1000");
}

bool FakeGvCameraAvailable(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':'))
    if (access((dir + "/" + program).c_str(), X_OK) == 0) return true;
  return false;
}

bool EnsureLoopbackAddress(const std::string& address, std::string* error) {
  in_addr a;
  if (!ParseLoopback(address, &a))
    throw std::invalid_argument("EnsureLoopbackAddress: not a 127.0.0.0/8 address: " + address);
  if (Assigned(a)) return true;
  const int rc = Run({"ip", "addr", "add", address + "/32", "dev", "lo"}, nullptr, true);
  if (rc != 0 || !Assigned(a)) {
    if (error) *error = "cannot add " + address + "/32 to lo (needs root and iproute2)";
    return false;
  }
  return true;
}

std::unique_ptr<FakeGvCamera> FakeGvCamera::Start(const FakeGvCameraOptions& options,
                                                  std::string* error) {
  options.Check();
  if (!FakeGvCameraAvailable(options.program)) {
    if (error) *error = options.program + " not found (Debian package aravis-tools)";
    return nullptr;
  }
  if (!EnsureLoopbackAddress(options.address, error)) return nullptr;
  in_addr a;
  ParseLoopback(options.address, &a);
  if (UdpBound(a, 3956)) {
    if (error) *error = options.address + ":3956 is already in use (another fake camera?)";
    return nullptr;
  }
  std::unique_ptr<FakeGvCamera> camera(new FakeGvCamera());
  camera->options_ = options;
  std::vector<std::string> argv = {options.program, "-i", options.address, "-s", options.serial};
  if (options.lost_packets_per_thousand > 0)
    argv.insert(argv.end(), {"-r", std::to_string(options.lost_packets_per_thousand)});
  if (Run(argv, &camera->pid_, false) != 0) {
    if (error) *error = "cannot start " + options.program;
    return nullptr;
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options.ready_timeout_ms);
  while (!UdpBound(a, 3956)) {
    int status;
    if (waitpid(camera->pid_, &status, WNOHANG) == camera->pid_) {
      camera->pid_ = -1;
      if (error) *error = options.program + " on " + options.address + " exited at start";
      return nullptr;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      if (error) *error = options.program + " on " + options.address + " did not come up";
      return nullptr;  // the destructor kills it
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return camera;
}

FakeGvCamera::~FakeGvCamera() {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  for (int i = 0; i < 100; ++i) {
    int status;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  Kill();
}

void FakeGvCamera::Kill() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  int status;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

double FakeGvCamera::CpuSeconds() const {
  if (pid_ <= 0) return -1;
  std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t paren = content.rfind(')');
  if (paren == std::string::npos) return -1;
  std::istringstream fields(content.substr(paren + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; fields >> field; ++i) {  // field 3 is the state
    if (i == 14) utime = std::stod(field);
    if (i == 15) {
      stime = std::stod(field);
      break;
    }
  }
  return (utime + stime) / sysconf(_SC_CLK_TCK);
}

}  // namespace mvcap
