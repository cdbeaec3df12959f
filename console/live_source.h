#pragma once
/// A frame source as the console sees it: frames pass through unchanged to the capture session,
/// the newest one is kept for the page (a reference, never a copy or a wait), and a recorded take
/// can loop so that a short take replays for as long as the console runs.

#include <memory>
#include <mutex>
#include <string>

#include "capture/frame_source.h"

namespace mvcap {

class LiveSource : public ForwardingSource {
 public:
  /// `loop`: when `inner` ends, restart it and continue the frame ids and timestamps (the gap
  /// between loops is one nominal frame period) instead of ending.
  LiveSource(std::unique_ptr<FrameSource> inner, bool loop);

  bool Start(std::string* error) override;
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override;
  /// Counters since Start(), summed over loops.
  SourceStats stats() const override;

  /// The newest frame delivered (empty image before the first). Thread-safe.
  Frame Latest() const;

 private:
  bool loop_;
  mutable std::mutex latest_mutex_;
  Frame latest_;
  SourceStats before_loops_;    ///< counters of the finished loops
  int64_t id_offset_ = 0;       ///< added to frame ids in the current loop
  int64_t time_offset_ns_ = 0;  ///< added to timestamps in the current loop
  int64_t loop_first_ts_ns_ = -1, loop_last_ts_ns_ = 0, loop_last_id_ = -1;
  int64_t last_host_ns_ = 0;  ///< host time of the last delivered frame

  bool Restart(std::string* error);
};

/// A frame's image as 8-bit BGR (Bayer demosaiced, grey expanded), scaled to `width` pixels wide
/// (0 or wider than the image: unscaled).
cv::Mat DisplayImage(const Frame& frame, int width);

}  // namespace mvcap
