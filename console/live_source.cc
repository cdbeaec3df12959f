#include "console/live_source.h"

#include <chrono>
#include <opencv2/imgproc.hpp>
#include <thread>

namespace mvcap {

LiveSource::LiveSource(std::unique_ptr<FrameSource> inner, bool loop)
    : ForwardingSource(std::move(inner)), loop_(loop) {}

bool LiveSource::Start(std::string* error) {
  before_loops_ = SourceStats();
  id_offset_ = 0;
  time_offset_ns_ = 0;
  loop_first_ts_ns_ = -1;
  loop_last_id_ = -1;
  return inner().Start(error);
}

bool LiveSource::Restart(std::string* error) {
  const SourceStats s = inner().stats();
  before_loops_.delivered += s.delivered;
  before_loops_.dropped += s.dropped;
  before_loops_.incomplete += s.incomplete;
  before_loops_.underruns += s.underruns;
  const double period_ns = inner().fps() > 0 ? 1e9 / inner().fps() : 40e6;
  id_offset_ += loop_last_id_ + 1;
  time_offset_ns_ += loop_last_ts_ns_ - loop_first_ts_ns_ + static_cast<int64_t>(period_ns);
  loop_first_ts_ns_ = -1;
  loop_last_id_ = -1;
  inner().Stop();
  return inner().Start(error);
}

GrabStatus LiveSource::Grab(int timeout_ms, Frame* frame, std::string* error) {
  GrabStatus status = inner().Grab(timeout_ms, frame, error);
  if (status == GrabStatus::kEnded && loop_ && loop_last_id_ >= 0) {
    if (!Restart(error)) return GrabStatus::kFailed;
    // Keep the recorded pace across the seam: the first frame of the next loop comes one
    // nominal period after the last one of this loop.
    const int64_t period_ns = static_cast<int64_t>(inner().fps() > 0 ? 1e9 / inner().fps() : 40e6);
    const int64_t wait_ns = last_host_ns_ + period_ns - MonotonicNowNs();
    if (wait_ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
    status = inner().Grab(timeout_ms, frame, error);
  }
  if (status != GrabStatus::kOk) return status;
  if (loop_first_ts_ns_ < 0) loop_first_ts_ns_ = frame->timestamp_ns;
  loop_last_ts_ns_ = frame->timestamp_ns;
  loop_last_id_ = frame->frame_id;
  last_host_ns_ = frame->host_timestamp_ns;
  frame->frame_id += id_offset_;
  frame->trigger_index += id_offset_;
  frame->timestamp_ns += time_offset_ns_;
  std::lock_guard<std::mutex> lock(latest_mutex_);
  latest_ = *frame;
  return status;
}

SourceStats LiveSource::stats() const {
  SourceStats s = inner().stats();
  s.delivered += before_loops_.delivered;
  s.dropped += before_loops_.dropped;
  s.incomplete += before_loops_.incomplete;
  s.underruns += before_loops_.underruns;
  if (s.first_frame_id >= 0 && id_offset_ > 0) s.first_frame_id = 0;
  if (s.last_frame_id >= 0) s.last_frame_id += id_offset_;
  return s;
}

Frame LiveSource::Latest() const {
  std::lock_guard<std::mutex> lock(latest_mutex_);
  return latest_;
}

cv::Mat DisplayImage(const Frame& frame, int width) {
  if (frame.image.empty()) return cv::Mat();
  cv::Mat bgr;
  const std::string& f = frame.pixel_format;
  if (frame.image.channels() == 3) {
    bgr = frame.image;
  } else if (f == "bayer_rg8") {
    cv::cvtColor(frame.image, bgr, cv::COLOR_BayerRG2BGR);
  } else if (f == "bayer_bg8") {
    cv::cvtColor(frame.image, bgr, cv::COLOR_BayerBG2BGR);
  } else if (f == "bayer_gr8") {
    cv::cvtColor(frame.image, bgr, cv::COLOR_BayerGR2BGR);
  } else if (f == "bayer_gb8") {
    cv::cvtColor(frame.image, bgr, cv::COLOR_BayerGB2BGR);
  } else {
    cv::cvtColor(frame.image, bgr, cv::COLOR_GRAY2BGR);
  }
  if (width <= 0 || width >= bgr.cols) return bgr;
  cv::Mat scaled;
  const int height = std::max(1, bgr.rows * width / bgr.cols);
  cv::resize(bgr, scaled, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return scaled;
}

}  // namespace mvcap
