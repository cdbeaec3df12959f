#pragma once
/// Per-(stream, camera, frame) seeds for the studio's renderers. Internal to studio/: not
/// installed.

#include <cstdint>

namespace mvcap {

/// A seed per (stream, camera, frame), mixed with splitmix64 so nearby indices decorrelate.
inline uint64_t MixSeed(uint64_t base, uint64_t stream, uint64_t camera, uint64_t frame) {
  uint64_t x = base ^ (stream * 0x9E3779B97F4A7C15ULL) ^ (camera << 32) ^ frame;
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

}  // namespace mvcap
