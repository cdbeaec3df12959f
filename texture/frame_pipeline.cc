#include "texture/frame_pipeline.h"

#include <exception>
#include <mutex>

#include "core/clock.h"
#include "core/parallel_for.h"

namespace mvcap {
namespace {

/// Brings `reader` to `frame` (reading through the frames before it, or seeking back) and reads
/// it into `images`.
bool ReadTakeFrame(TakeReader* reader, int frame, std::vector<cv::Mat>* images,
                   std::string* error) {
  std::vector<cv::Mat> skipped;
  while (reader->next_frame() < frame) {
    if (!reader->Read(&skipped, error)) {
      if (error->empty())
        *error = "frame " + std::to_string(reader->next_frame()) + ": past the end of the take";
      return false;
    }
  }
  if (reader->next_frame() != frame && !reader->Seek(frame, error)) return false;
  if (!reader->Read(images, error)) {
    if (error->empty()) *error = "frame " + std::to_string(frame) + ": past the end of the take";
    return false;
  }
  return true;
}

}  // namespace

bool ForEachFrameInParallel(
    TakeReader* reader, const std::vector<int>& frames, int threads,
    const std::function<void(int slot, const std::vector<cv::Mat>& images)>& work,
    FramePipelineTimes* times, std::string* error) {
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
        const bool ok = ReadTakeFrame(reader, frames[slot], &images, &e);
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
