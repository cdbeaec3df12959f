#include "capture/v4l2_convert.h"

#include <libv4l-plugin.h>
#include <libv4lconvert.h>
#include <linux/videodev2.h>

#include <cerrno>
#include <cstring>

namespace mvcap {

struct V4l2Converter::Impl {
  v4lconvert_data* data = nullptr;
  ~Impl() {
    if (data) v4lconvert_destroy(data);
  }
};

V4l2Converter::~V4l2Converter() = default;

namespace {
// Device operations of a capture device that has no controls: QUERYCAP answers, the rest fail.
int DetachedIoctl(void*, int, unsigned long request, void* arg) {
  if (request == VIDIOC_QUERYCAP) {
    auto* cap = static_cast<v4l2_capability*>(arg);
    std::memset(cap, 0, sizeof(*cap));
    std::strcpy(reinterpret_cast<char*>(cap->driver), "mvcap-detached");
    std::strcpy(reinterpret_cast<char*>(cap->card), "mvcap detached converter");
    cap->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
    cap->device_caps = cap->capabilities;
    return 0;
  }
  errno = EINVAL;
  return -1;
}
ssize_t DetachedRead(void*, int, void*, size_t) {
  errno = EINVAL;
  return -1;
}
ssize_t DetachedWrite(void*, int, const void*, size_t) {
  errno = EINVAL;
  return -1;
}
const libv4l_dev_ops kDetachedOps = {nullptr,       nullptr, DetachedIoctl, DetachedRead,
                                     DetachedWrite, nullptr, nullptr,       nullptr,
                                     nullptr,       nullptr, nullptr,       nullptr};
}  // namespace

std::unique_ptr<V4l2Converter> V4l2Converter::CreateDetached(std::string* error) {
  std::unique_ptr<V4l2Converter> converter(new V4l2Converter());
  converter->impl_ = std::make_unique<Impl>();
  converter->impl_->data = v4lconvert_create_with_dev_ops(-1, nullptr, &kDetachedOps);
  if (!converter->impl_->data) {
    if (error) *error = "libv4lconvert: cannot create a detached converter";
    return nullptr;
  }
  return converter;
}

std::unique_ptr<V4l2Converter> V4l2Converter::Create(int fd, std::string* error) {
  std::unique_ptr<V4l2Converter> converter(new V4l2Converter());
  converter->impl_ = std::make_unique<Impl>();
  converter->impl_->data = v4lconvert_create(fd);
  if (!converter->impl_->data) {
    if (error) *error = "libv4lconvert: cannot create converter";
    return nullptr;
  }
  return converter;
}

bool V4l2Converter::ToBgr(uint32_t fourcc, int width, int height, const uint8_t* data, size_t size,
                          cv::Mat* bgr, std::string* error) {
  v4l2_format src{};
  src.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  src.fmt.pix.width = width;
  src.fmt.pix.height = height;
  src.fmt.pix.pixelformat = fourcc;
  src.fmt.pix.field = V4L2_FIELD_NONE;
  if (fourcc == V4L2_PIX_FMT_YUYV) {
    src.fmt.pix.bytesperline = width * 2;
    src.fmt.pix.sizeimage = width * height * 2;
  } else if (fourcc == V4L2_PIX_FMT_GREY) {
    src.fmt.pix.bytesperline = width;
    src.fmt.pix.sizeimage = width * height;
  } else {
    src.fmt.pix.sizeimage = static_cast<uint32_t>(size);
  }
  v4l2_format dst = src;
  dst.fmt.pix.pixelformat = V4L2_PIX_FMT_BGR24;
  dst.fmt.pix.bytesperline = width * 3;
  dst.fmt.pix.sizeimage = width * height * 3;
  bgr->create(height, width, CV_8UC3);
  const int n =
      v4lconvert_convert(impl_->data, &src, &dst, const_cast<uint8_t*>(data),
                         static_cast<int>(size), bgr->data, static_cast<int>(bgr->total() * 3));
  if (n < 0) {
    if (error) *error = std::string("libv4lconvert: ") + v4lconvert_get_error_message(impl_->data);
    return false;
  }
  return true;
}

}  // namespace mvcap
