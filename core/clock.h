#pragma once
/// The steady clock every module times itself with.

#include <chrono>

namespace mvcap {

using SteadyClock = std::chrono::steady_clock;

/// Seconds from `since` to now on the steady clock (monotonic; never negative).
double Seconds(SteadyClock::time_point since);

/// Seconds from `a` to `b` (negative when b is before a).
double Seconds(SteadyClock::time_point a, SteadyClock::time_point b);

}  // namespace mvcap
