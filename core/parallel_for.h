#pragma once
/// A strided parallel loop over a few independent items (the cameras of a rig): no pool, no
/// queue, the caller's thread among the workers.

#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

namespace mvcap {

/// Calls fn(i) for every i in [0, n) on up to `threads` threads, the caller's included: thread
/// t takes i = t, t + T, t + 2T, ... with T = min(threads, n) (at least 1). Each call must write
/// only its own outputs, so the result does not depend on the thread count. An exception thrown
/// by fn on another thread terminates the program (std::thread), as a broken contract should.
template <typename Fn>
void ParallelForStrided(int n, int threads, const Fn& fn) {
  const int stride = std::max(1, std::min(threads, n));
  std::vector<std::thread> pool;
  for (int t = 1; t < stride; ++t)
    pool.emplace_back([&, t] {
      for (int i = t; i < n; i += stride) fn(i);
    });
  for (int i = 0; i < n; i += stride) fn(i);
  for (std::thread& th : pool) th.join();
}

/// Calls fn(begin, end) on up to `threads` contiguous blocks that together cover [0, n) once
/// (block t is [n t / T, n (t + 1) / T), T = min(threads, n)), each block on its own thread,
/// the caller's included; nothing is called when n <= 0. Same contract as ParallelForStrided.
template <typename Fn>
void ParallelForBlocks(int n, int threads, const Fn& fn) {
  if (n <= 0) return;
  const int blocks = std::max(1, std::min(threads, n));
  ParallelForStrided(blocks, blocks, [&](int t) {
    fn(static_cast<int>(int64_t(n) * t / blocks), static_cast<int>(int64_t(n) * (t + 1) / blocks));
  });
}

}  // namespace mvcap
