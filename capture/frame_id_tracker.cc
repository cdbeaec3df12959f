#include "capture/frame_id_tracker.h"

namespace mvcap {

int64_t FrameIdTracker::Observe(int64_t id) {
  if (last_raw_id_ < 0) {
    first_raw_id_ = last_raw_id_ = id;
    last_sequence_ = 0;
    return 0;
  }
  int64_t delta = id - last_raw_id_;
  if (wrap_modulus_ > 0 && delta <= 0) {
    // Wrapped if the id went back by more than half the range.
    const int64_t range = wrap_modulus_ - first_valid_;
    if (-delta > range / 2) delta += range;
  }
  if (delta <= 0) return -1;
  last_raw_id_ = id;
  last_sequence_ += delta;
  skipped_ += delta - 1;
  return delta - 1;
}

}  // namespace mvcap
