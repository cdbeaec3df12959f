#include "texture/dynamic_frames.h"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>

#include "core/clock.h"
#include "core/parallel_for.h"

namespace mvcap {

bool MakeDynamicFrames(const StaticFusion& fusion, const std::vector<Eigen::Vector3f>& static_bgr,
                       float prior, const SeamLeveller* leveller,
                       const std::vector<int>& take_frames, int threads,
                       const DynamicFrameSink& sink, DynamicFramesSummary* summary,
                       std::string* error) {
  const int n = fusion.frames();
  if (static_cast<int>(take_frames.size()) != n)
    throw std::invalid_argument("MakeDynamicFrames: one take frame per fused frame expected");
  DynamicFramesSummary s;
  std::mutex mutex;
  std::condition_variable turn_changed;
  int next = 0, turn = 0;  // the next frame to make, the next frame for the sink
  bool stop = false;
  std::string sink_error;
  std::exception_ptr thrown;
  double jump_before = 0, jump_after = 0;
  const int workers = std::max(1, std::min(threads, n));
  std::vector<double> make_s(workers, 0.0);
  // Waits for frame k's turn at the sink; false when the run stopped.
  auto wait_for_turn = [&](int k) {
    std::unique_lock<std::mutex> lock(mutex);
    turn_changed.wait(lock, [&] { return stop || turn == k; });
    return !stop;
  };
  auto finish_turn = [&](int k, bool ok) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (ok)
        turn = k + 1;
      else
        stop = true;
    }
    turn_changed.notify_all();
  };
  ParallelForStrided(workers, workers, [&](int worker) {
    std::vector<cv::Vec3b> bgr;
    for (;;) {
      int k;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (stop || next >= n) return;
        k = next++;
      }
      try {
        const auto t = SteadyClock::now();
        fusion.Frame(k, static_bgr, prior, &bgr, 1);
        SeamLevellingSummary levelled;
        if (leveller) levelled = leveller->Level(&bgr, 1);
        make_s[worker] += Seconds(t);
        if (!wait_for_turn(k)) return;
        // Only this thread runs between its turn starting and finish_turn.
        const auto t_sink = SteadyClock::now();
        std::string e;
        const bool ok = !sink || sink(take_frames[k], bgr, &e);
        s.sink_s += Seconds(t_sink);
        if (leveller) {
          jump_before += levelled.seam_jump_before, jump_after += levelled.seam_jump_after;
          s.levelling = levelled;
        }
        if (!ok) sink_error = e;
        finish_turn(k, ok);
      } catch (...) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (!thrown) thrown = std::current_exception();
        }
        finish_turn(k, false);
        return;
      }
    }
  });
  if (thrown) std::rethrow_exception(thrown);
  if (stop) {
    *error = sink_error;
    return false;
  }
  if (leveller && n > 0)
    s.levelling.seam_jump_before = jump_before / n, s.levelling.seam_jump_after = jump_after / n;
  for (double t : make_s) s.make_s += t;
  *summary = s;
  return true;
}

}  // namespace mvcap
