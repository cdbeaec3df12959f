#pragma once
/// A V4L2 camera (USB webcam, capture card) through the V4L2 streaming API with mmap buffers;
/// MJPEG and YUYV frames are converted to BGR with libv4lconvert.

#include <memory>
#include <string>
#include <vector>

#include "capture/camera_info.h"
#include "capture/frame_source.h"
#include "capture/v4l2_format.h"

namespace mvcap {

struct V4l2SourceOptions {
  std::string device = "/dev/video0";
  std::string name;        ///< "" uses the device basename ("video0")
  std::string fourcc;      ///< "MJPG", "YUYV", "GREY"; "" chooses (MJPG first)
  int width = 640;         ///< pixels (the closest offered size is used)
  int height = 480;        ///< pixels
  double frame_rate = 30;  ///< frames per second (the closest offered rate is used)
  double exposure_us = 0;  ///< manual exposure, microseconds; 0 leaves auto exposure
  int num_buffers = 4;     ///< mmap buffers (>= 2)
  void Check() const;
};

class V4l2Source : public FrameSource {
 public:
  /// Opens the device, negotiates the mode (ChooseV4l2Mode over what the device enumerates),
  /// sets S_FMT / S_PARM / exposure. Returns nullptr with one line naming the device on failure.
  static std::unique_ptr<V4l2Source> Open(const V4l2SourceOptions& options, std::string* error);
  ~V4l2Source() override;

  bool Start(std::string* error) override;
  /// Dequeues one buffer (poll with timeout). Sequence-number gaps and buffers flagged
  /// V4L2_BUF_FLAG_ERROR count as dropped; ENODEV (unplugged) returns kFailed.
  GrabStatus Grab(int timeout_ms, Frame* frame, std::string* error) override;
  void Stop() override;
  SourceStats stats() const override;
  /// The mode negotiated.
  const V4l2Mode& mode() const;

 private:
  V4l2Source();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Enumerates every mode a V4L2 device offers (fourcc x discrete size x discrete interval).
bool EnumerateV4l2Modes(int fd, std::vector<V4l2Mode>* modes, std::string* error);
/// Lists /dev/video* capture devices; `with_modes` enumerates their modes.
std::vector<CameraInfo> ListV4l2Cameras(bool with_modes);

}  // namespace mvcap
