#pragma once
/// Runs Aravis's fake GigE Vision camera (arv-fake-gv-camera-0.8, Debian aravis-tools) as a
/// child process on a loopback address, for tests and benchmarks. Traffic stays on 127.0.0.0/8.

#include <sys/types.h>

#include <memory>
#include <string>

namespace mvcap {

struct FakeGvCameraOptions {
  std::string address = "127.0.0.1";  ///< loopback address to bind (127.0.0.0/8 only)
  std::string serial = "GV01";        ///< serial number (-s)
  int lost_packets_per_thousand = 0;  ///< GVSP packets the camera drops on purpose (-r)
  std::string program = "arv-fake-gv-camera-0.8";
  /// How long Start() waits for the camera's GVCP port (UDP 3956) to be bound, ms.
  int ready_timeout_ms = 5000;
  void Check() const;
};

/// One fake camera process. The destructor stops it (SIGTERM, then SIGKILL) and reaps it.
class FakeGvCamera {
 public:
  /// Adds the address to `lo` when needed (EnsureLoopbackAddress), starts the program and waits
  /// until it listens. Returns nullptr with a message when the program is missing, the address
  /// cannot be added (needs root) or the camera does not come up.
  static std::unique_ptr<FakeGvCamera> Start(const FakeGvCameraOptions& options,
                                             std::string* error);
  ~FakeGvCamera();
  pid_t pid() const { return pid_; }
  const std::string& address() const { return options_.address; }
  const std::string& serial() const { return options_.serial; }
  /// Kills the process with SIGKILL (a camera that dies: no goodbye on the wire) and reaps it.
  void Kill();
  /// User + system CPU time the process has used so far, s (from /proc/<pid>/stat); -1 once gone.
  double CpuSeconds() const;

 private:
  FakeGvCamera() = default;
  FakeGvCameraOptions options_;
  pid_t pid_ = -1;
};

/// Makes sure `address` (in 127.0.0.0/8) is assigned to the loopback interface, adding it with
/// `ip addr add <address>/32 dev lo` when no interface has it. Returns false with a message if
/// that fails (not root, no `ip`). Throws std::invalid_argument for a non-loopback address.
bool EnsureLoopbackAddress(const std::string& address, std::string* error);

/// True when the program can be found on PATH.
bool FakeGvCameraAvailable(const std::string& program = "arv-fake-gv-camera-0.8");

}  // namespace mvcap
