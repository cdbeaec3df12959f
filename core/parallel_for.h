#pragma once
/// Parallel loops over independent items: a strided one and one over contiguous blocks, each
/// with its own threads (no pool, no queue, the caller's thread among the workers), and one on
/// OpenCV's thread pool for loops run many times per frame, where starting threads would cost
/// more than the work.

#include <algorithm>
#include <cstdint>
#include <opencv2/core/utility.hpp>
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

/// Calls fn(i) for every i in [0, n) on OpenCV's thread pool (cv::parallel_for_ with one
/// stripe per item), or in order on the caller's thread when threads <= 1 or n <= 1. As with
/// ParallelForStrided, each call must write only its own outputs, so the result does not depend
/// on the thread count.
template <typename Fn>
void ParallelForPooled(int n, int threads, const Fn& fn) {
  if (threads <= 1 || n <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  cv::parallel_for_(
      cv::Range(0, n),
      [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) fn(i);
      },
      n);
}

}  // namespace mvcap
