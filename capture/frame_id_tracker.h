#pragma once
/// Counts dropped frames from the ids a camera gives its frames (GigE Vision block ids, V4L2
/// sequence numbers): every id skipped between two observed frames is one drop.

#include <cstdint>

namespace mvcap {

class FrameIdTracker {
 public:
  /// `wrap_modulus`: ids wrap from wrap_modulus - 1 back to `first_valid` (GigE Vision 1.x block
  /// ids are 16-bit and skip 0: modulus 65536, first_valid 1). 0 means ids never wrap.
  explicit FrameIdTracker(int64_t wrap_modulus = 0, int64_t first_valid = 0)
      : wrap_modulus_(wrap_modulus), first_valid_(first_valid) {}

  /// Records frame `id` (complete or not) and returns how many ids were skipped since the
  /// previous one (0 for the first id and for consecutive ids). An id equal to or behind the
  /// previous one (a duplicate or reordered buffer) returns -1 and changes nothing.
  /// The returned value is the unwrapped sequence delta minus one.
  int64_t Observe(int64_t id);

  /// Unwrapped id of the last observed frame (the first frame is 0), -1 before any.
  int64_t last_sequence() const { return last_sequence_; }
  int64_t first_raw_id() const { return first_raw_id_; }
  int64_t last_raw_id() const { return last_raw_id_; }
  /// Frames skipped in total.
  int64_t skipped() const { return skipped_; }
  /// Number of ids from the first to the last observed one, inclusive (0 before any).
  int64_t span() const { return last_sequence_ + 1; }

 private:
  int64_t wrap_modulus_;
  int64_t first_valid_;
  int64_t first_raw_id_ = -1;
  int64_t last_raw_id_ = -1;
  int64_t last_sequence_ = -1;
  int64_t skipped_ = 0;
};

}  // namespace mvcap
