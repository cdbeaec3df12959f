#include "texture/frame_pipeline.h"

#include <algorithm>
#include <exception>
#include <mutex>

#include "core/clock.h"
#include "core/parallel_for.h"

namespace mvcap {
namespace {

/// Brings `reader` to `frame` (reading through the frames before it, or seeking back) and reads
/// it into `images`, or takes it from `reuse`; offers what it decodes to `keep`.
bool ReadTakeFrame(TakeReader* reader, int frame, std::vector<cv::Mat>* images,
                   DecodedFrameCache* keep, DecodedFrameCache* reuse, std::string* error) {
  if (reuse && reuse->Take(frame, images)) return true;
  std::vector<cv::Mat> skipped;
  while (reader->next_frame() < frame) {
    const int64_t at = reader->next_frame();
    if (keep) skipped.clear();  // fresh buffers: the kept ones must not be decoded into again
    if (!reader->Read(&skipped, error)) {
      if (error->empty())
        *error = "frame " + std::to_string(reader->next_frame()) + ": past the end of the take";
      return false;
    }
    if (keep) keep->Offer(static_cast<int>(at), skipped);
  }
  if (reader->next_frame() != frame && !reader->Seek(frame, error)) return false;
  if (keep) images->clear();
  if (!reader->Read(images, error)) {
    if (error->empty()) *error = "frame " + std::to_string(frame) + ": past the end of the take";
    return false;
  }
  if (keep) keep->Offer(frame, *images);
  return true;
}

}  // namespace

DecodedFrameCache::DecodedFrameCache(const std::vector<int>& wanted, int64_t budget_bytes)
    : wanted_(wanted), budget_bytes_(budget_bytes) {
  std::sort(wanted_.begin(), wanted_.end());
}

void DecodedFrameCache::Offer(int frame, const std::vector<cv::Mat>& images) {
  if (!std::binary_search(wanted_.begin(), wanted_.end(), frame) || kept_.count(frame)) return;
  int64_t bytes = 0;
  for (const cv::Mat& m : images) bytes += static_cast<int64_t>(m.total() * m.elemSize());
  if (bytes_ + bytes > budget_bytes_) return;
  bytes_ += bytes;
  kept_[frame] = images;
}

bool DecodedFrameCache::Take(int frame, std::vector<cv::Mat>* images) {
  auto it = kept_.find(frame);
  if (it == kept_.end()) return false;
  for (const cv::Mat& m : it->second) bytes_ -= static_cast<int64_t>(m.total() * m.elemSize());
  *images = std::move(it->second);
  kept_.erase(it);
  return true;
}

bool ForEachFrameInParallel(
    TakeReader* reader, const std::vector<int>& frames, int threads,
    const std::function<void(int slot, const std::vector<cv::Mat>& images)>& work,
    FramePipelineTimes* times, std::string* error, DecodedFrameCache* keep,
    DecodedFrameCache* reuse) {
  const auto t_start = SteadyClock::now();
  const int n = static_cast<int>(frames.size());
  std::mutex mutex;
  int next = 0;
  bool stop = false;
  std::string read_error;
  std::exception_ptr thrown;
  std::vector<double> work_s(std::max(1, threads), 0.0);
  double read_s = 0;
  ParallelForStrided(std::max(1, std::min(threads, n)), threads, [&](int worker) {
    std::vector<cv::Mat> images;
    for (;;) {
      int slot;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (stop || next >= n) return;
        slot = next++;
        const auto t = SteadyClock::now();
        std::string e;
        const bool ok = ReadTakeFrame(reader, frames[slot], &images, keep, reuse, &e);
        read_s += Seconds(t);
        if (!ok) {
          stop = true;
          read_error = e;
          return;
        }
      }
      const auto t = SteadyClock::now();
      try {
        work(slot, images);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!thrown) thrown = std::current_exception();
        stop = true;
        return;
      }
      work_s[worker] += Seconds(t);
    }
  });
  if (times) {
    times->read_s += read_s;
    for (double s : work_s) times->work_s += s;
    times->wall_s += Seconds(t_start);
  }
  if (thrown) std::rethrow_exception(thrown);
  if (!read_error.empty()) {
    *error = read_error;
    return false;
  }
  return true;
}

}  // namespace mvcap
