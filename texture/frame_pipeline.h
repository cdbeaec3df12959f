#pragma once
/// Work on a take's frames in parallel over frames: one reader, read in frame order under a
/// lock, and each frame's work on one worker thread (the caller's among them). The read is the
/// only serial part, so on a few cores this scales where per-frame work spread over texels
/// would wait on its serial steps (view selection, quantisation).

#include <cstdint>
#include <functional>
#include <map>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "capture/take_reader.h"

namespace mvcap {

/// What ForEachFrameInParallel measured.
struct FramePipelineTimes {
  double read_s = 0;  ///< seconds spent reading (serial, under the lock)
  double work_s = 0;  ///< seconds in `work`, summed over the worker threads
  double wall_s = 0;  ///< seconds from start to the last worker's end
};

/// Decoded framesets (one image per take camera) kept by one pass over a take for a later pass
/// over the same frames, so the later pass does not decode them again: only frames in `wanted`,
/// while their images fit in `budget_bytes`. Not thread-safe (ForEachFrameInParallel uses it
/// under its read lock).
class DecodedFrameCache {
 public:
  DecodedFrameCache(const std::vector<int>& wanted, int64_t budget_bytes);
  /// Keeps `images` (shared, not copied: their buffers must not be written afterwards) when
  /// `frame` is wanted, not kept yet, and fits the budget.
  void Offer(int frame, const std::vector<cv::Mat>& images);
  /// Moves the kept images of `frame` into `images` and forgets them; false when not kept.
  bool Take(int frame, std::vector<cv::Mat>* images);
  int64_t bytes() const { return bytes_; }

 private:
  std::vector<int> wanted_;  // sorted
  int64_t budget_bytes_, bytes_ = 0;
  std::map<int, std::vector<cv::Mat>> kept_;
};

/// Reads take frames `frames` (increasing) with `reader` and calls `work(slot, images)` for every
/// slot (index into `frames`) with that frame's images (one per take camera; valid during the
/// call only: the worker's next read reuses them), on up to `threads`
/// threads; each call runs on one thread, and calls for different slots may run at once, so work
/// must write only slot `slot`'s outputs (then the result does not depend on `threads`). A frame
/// ahead of the reader is reached by reading through (decoding the frames between), one behind it
/// by a seek. Returns false with the first read error ("frame N: ..."; later slots are not
/// started). An exception thrown by `work` stops the other workers taking frames and is rethrown
/// on the caller's thread. `keep` (may be null): every frameset decoded on the way (the frames
/// read and those read through) is offered to it, for a later pass; `reuse` (may be null): a
/// frame kept there is taken from it instead of being read.
bool ForEachFrameInParallel(
    TakeReader* reader, const std::vector<int>& frames, int threads,
    const std::function<void(int slot, const std::vector<cv::Mat>& images)>& work,
    FramePipelineTimes* times, std::string* error, DecodedFrameCache* keep = nullptr,
    DecodedFrameCache* reuse = nullptr);

}  // namespace mvcap
