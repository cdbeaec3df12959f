#pragma once
/// Fires a software trigger on every source together, at a fixed rate, from its own thread.

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.h"

namespace mvcap {

class SoftwareTriggerClock {
 public:
  SoftwareTriggerClock() = default;
  ~SoftwareTriggerClock() { Stop(); }
  /// Starts firing all `sources` back to back every 1/rate_hz s, `count` times (0 = until
  /// Stop()). The sources must outlive the clock. rate_hz <= 0 throws std::invalid_argument.
  void Start(const std::vector<FrameSource*>& sources, double rate_hz, int64_t count);
  /// Stops and joins the thread; safe to call twice.
  void Stop();
  /// Triggers fired (one per round, for all sources) and failed source triggers so far.
  int64_t fired() const { return fired_.load(); }
  int64_t failures() const { return failures_.load(); }
  /// True once `count` rounds were fired.
  bool done() const { return done_.load(); }

 private:
  std::vector<FrameSource*> sources_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> done_{false};
  std::atomic<int64_t> fired_{0};
  std::atomic<int64_t> failures_{0};
};

}  // namespace mvcap
