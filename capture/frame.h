#pragma once
/// One image delivered by a frame source, with its identity and time.

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

namespace mvcap {

/// A captured frame. `image` is rows x cols, CV_8UC1 for mono8 / bayer_*8 and CV_8UC3 (BGR) for
/// bgr8; it may share memory with other Frames (cv::Mat reference counting), so clone before
/// writing into it.
struct Frame {
  cv::Mat image;
  /// Capture time, ns, on the source's clock (FrameSource::clock(): "device" or
  /// "host-monotonic"; a replayed take keeps its recorded timestamps).
  int64_t timestamp_ns = 0;
  /// Host CLOCK_MONOTONIC time at which the frame was handed to the caller, ns.
  int64_t host_timestamp_ns = 0;
  /// The id the source gave the frame: the GigE Vision block id, the V4L2 sequence number, the
  /// frame index of a recorded take. Ids increase by one per frame the camera sent; a gap is a
  /// drop.
  int64_t frame_id = 0;
  /// Index of the trigger that produced the frame (frame_id minus the first frame id of the
  /// acquisition); framesets in trigger mode group by it.
  int64_t trigger_index = 0;
  /// "mono8", "bgr8", "bayer_rg8", "bayer_bg8", "bayer_gr8", "bayer_gb8".
  std::string pixel_format = "mono8";
};

/// CLOCK_MONOTONIC now, ns.
int64_t MonotonicNowNs();

}  // namespace mvcap
