#include "core/clock.h"

namespace mvcap {

double Seconds(SteadyClock::time_point since) { return Seconds(since, SteadyClock::now()); }

double Seconds(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace mvcap
