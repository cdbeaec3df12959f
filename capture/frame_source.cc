#include "capture/frame_source.h"

#include <time.h>

#include "capture/trigger_mode.h"

namespace mvcap {

int64_t MonotonicNowNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

const char* GrabStatusName(GrabStatus status) {
  switch (status) {
    case GrabStatus::kOk:
      return "ok";
    case GrabStatus::kTimeout:
      return "timeout";
    case GrabStatus::kEnded:
      return "ended";
    case GrabStatus::kFailed:
      return "failed";
  }
  return "?";
}

const char* TriggerModeName(TriggerMode mode) {
  switch (mode) {
    case TriggerMode::kFree:
      return "free";
    case TriggerMode::kSoftware:
      return "software";
    case TriggerMode::kHardware:
      return "hardware";
  }
  return "?";
}

std::optional<TriggerMode> ParseTriggerMode(const std::string& name) {
  if (name == "free") return TriggerMode::kFree;
  if (name == "software") return TriggerMode::kSoftware;
  if (name == "hardware") return TriggerMode::kHardware;
  return std::nullopt;
}

}  // namespace mvcap
