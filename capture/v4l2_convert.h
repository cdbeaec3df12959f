#pragma once
/// Converts V4L2 frames (MJPEG, YUYV, GREY, ...) to BGR through libv4lconvert.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

namespace mvcap {

class V4l2Converter {
 public:
  /// `fd` is the device's file descriptor (libv4lconvert queries it for quirks); any open fd
  /// of a V4L2 device. Returns nullptr with a message on failure.
  static std::unique_ptr<V4l2Converter> Create(int fd, std::string* error);
  /// A converter bound to no device (libv4lconvert sees a bare capture device with no controls
  /// or quirks): the same conversion code, for tests and for frames read from files.
  static std::unique_ptr<V4l2Converter> CreateDetached(std::string* error);
  ~V4l2Converter();
  /// Converts one frame of `fourcc` (width x height, `size` bytes; MJPEG frames are variable size)
  /// into `bgr` (height x width CV_8UC3). Returns false with libv4lconvert's message on a corrupt
  /// or unsupported frame.
  bool ToBgr(uint32_t fourcc, int width, int height, const uint8_t* data, size_t size, cv::Mat* bgr,
             std::string* error);

 private:
  V4l2Converter() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
