#include "capture/software_trigger.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace mvcap {

void SoftwareTriggerClock::Start(const std::vector<FrameSource*>& sources, double rate_hz,
                                 int64_t count) {
  if (!(rate_hz > 0)) throw std::invalid_argument("SoftwareTriggerClock: rate_hz must be > 0");
  Stop();
  sources_ = sources;
  stop_ = false;
  done_ = false;
  fired_ = 0;
  failures_ = 0;
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / rate_hz)));
  thread_ = std::thread([this, period, count] {
    auto next = std::chrono::steady_clock::now();
    while (!stop_.load() && (count == 0 || fired_.load() < count)) {
      for (FrameSource* source : sources_) {
        std::string error;
        if (!source->SoftwareTrigger(&error)) {
          if (failures_.fetch_add(1) < 5) spdlog::warn("{}", error);
        }
      }
      fired_.fetch_add(1);
      next += period;
      std::this_thread::sleep_until(next);
    }
    done_ = true;
  });
}

void SoftwareTriggerClock::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace mvcap
