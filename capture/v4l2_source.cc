#include "capture/v4l2_source.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "capture/frame_id_tracker.h"
#include "capture/v4l2_convert.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

int Xioctl(int fd, unsigned long request, void* arg) {
  int r;
  do r = ioctl(fd, request, arg);
  while (r == -1 && errno == EINTR);
  return r;
}

std::string Errno() { return std::strerror(errno); }

}  // namespace

void V4l2SourceOptions::Check() const {
  if (device.empty()) throw std::invalid_argument("V4l2SourceOptions: empty device");
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("V4l2SourceOptions: width/height <= 0");
  if (!(frame_rate > 0)) throw std::invalid_argument("V4l2SourceOptions: frame_rate <= 0");
  if (exposure_us < 0) throw std::invalid_argument("V4l2SourceOptions: exposure_us < 0");
  if (num_buffers < 2) throw std::invalid_argument("V4l2SourceOptions: num_buffers < 2");
  if (!fourcc.empty() && fourcc.size() != 4)
    throw std::invalid_argument("V4l2SourceOptions: fourcc must have four characters");
}

bool EnumerateV4l2Modes(int fd, std::vector<V4l2Mode>* modes, std::string* error) {
  v4l2_fmtdesc desc{};
  desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  for (desc.index = 0; Xioctl(fd, VIDIOC_ENUM_FMT, &desc) == 0; ++desc.index) {
    v4l2_frmsizeenum size{};
    size.pixel_format = desc.pixelformat;
    for (size.index = 0; Xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &size) == 0; ++size.index) {
      std::vector<std::pair<int, int>> sizes;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        sizes.push_back({int(size.discrete.width), int(size.discrete.height)});
      } else {  // stepwise / continuous: offer the bounds
        sizes.push_back({int(size.stepwise.min_width), int(size.stepwise.min_height)});
        sizes.push_back({int(size.stepwise.max_width), int(size.stepwise.max_height)});
      }
      for (auto [w, h] : sizes) {
        v4l2_frmivalenum interval{};
        interval.pixel_format = desc.pixelformat;
        interval.width = w;
        interval.height = h;
        bool any = false;
        for (interval.index = 0; Xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &interval) == 0;
             ++interval.index) {
          const v4l2_fract f = interval.type == V4L2_FRMIVAL_TYPE_DISCRETE ? interval.discrete
                                                                           : interval.stepwise.min;
          if (f.numerator > 0)
            modes->push_back({desc.pixelformat, w, h, double(f.denominator) / f.numerator});
          any = true;
          if (interval.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
        }
        if (!any) modes->push_back({desc.pixelformat, w, h, 0});
      }
      if (size.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
    }
  }
  if (modes->empty()) {
    if (error) *error = "no capture formats enumerated";
    return false;
  }
  return true;
}

struct V4l2Source::Impl {
  V4l2SourceOptions options;
  std::string name;
  int fd = -1;
  V4l2Mode mode;
  std::unique_ptr<V4l2Converter> converter;
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };
  std::vector<Buffer> buffers;
  bool streaming = false;
  FrameIdTracker ids{int64_t{1} << 32, 0};
  SourceStats stats;
  ~Impl() {
    Stop();
    if (fd >= 0) close(fd);
  }
  void Stop() {
    if (streaming) {
      v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      Xioctl(fd, VIDIOC_STREAMOFF, &type);
      streaming = false;
    }
    for (Buffer& b : buffers)
      if (b.start) munmap(b.start, b.length);
    buffers.clear();
    if (fd >= 0) {
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      req.count = 0;
      Xioctl(fd, VIDIOC_REQBUFS, &req);
    }
  }
};

V4l2Source::V4l2Source() : impl_(std::make_unique<Impl>()) {}
V4l2Source::~V4l2Source() = default;

std::unique_ptr<V4l2Source> V4l2Source::Open(const V4l2SourceOptions& options, std::string* error) {
  options.Check();
  std::unique_ptr<V4l2Source> source(new V4l2Source());
  Impl& d = *source->impl_;
  d.options = options;
  d.name = options.name.empty() ? fs::path(options.device).filename().string() : options.name;
  auto fail = [&](const std::string& what) -> std::unique_ptr<V4l2Source> {
    if (error) *error = "v4l2:" + options.device + ": " + what;
    return nullptr;
  };
  d.fd = open(options.device.c_str(), O_RDWR | O_NONBLOCK);
  if (d.fd < 0) return fail("cannot open: " + Errno());
  v4l2_capability cap{};
  if (Xioctl(d.fd, VIDIOC_QUERYCAP, &cap) < 0) return fail("not a V4L2 device: " + Errno());
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) return fail("not a video capture device");
  if (!(caps & V4L2_CAP_STREAMING)) return fail("no streaming I/O");
  std::vector<V4l2Mode> modes;
  std::string message;
  if (!EnumerateV4l2Modes(d.fd, &modes, &message)) return fail(message);
  V4l2ModeRequest request;
  request.fourcc = options.fourcc;
  request.width = options.width;
  request.height = options.height;
  request.fps = options.frame_rate;
  const auto chosen = ChooseV4l2Mode(modes, request);
  if (!chosen)
    return fail(
        "no supported mode (MJPG, YUYV, GREY" +
        (options.fourcc.empty() ? std::string() : ", or " + options.fourcc + " not offered") + ")");
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = chosen->width;
  fmt.fmt.pix.height = chosen->height;
  fmt.fmt.pix.pixelformat = chosen->fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (Xioctl(d.fd, VIDIOC_S_FMT, &fmt) < 0)
    return fail("VIDIOC_S_FMT " + V4l2ModeString(*chosen) + ": " + Errno());
  d.mode = {fmt.fmt.pix.pixelformat, int(fmt.fmt.pix.width), int(fmt.fmt.pix.height), chosen->fps};
  if (chosen->fps > 0) {
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe.numerator = 1000;
    parm.parm.capture.timeperframe.denominator = static_cast<uint32_t>(chosen->fps * 1000 + 0.5);
    if (Xioctl(d.fd, VIDIOC_S_PARM, &parm) == 0 && parm.parm.capture.timeperframe.numerator > 0)
      d.mode.fps = double(parm.parm.capture.timeperframe.denominator) /
                   parm.parm.capture.timeperframe.numerator;
  }
  if (options.exposure_us > 0) {
    v4l2_control control{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
    Xioctl(d.fd, VIDIOC_S_CTRL, &control);
    control = {V4L2_CID_EXPOSURE_ABSOLUTE, static_cast<int>(options.exposure_us / 100 + 0.5)};
    if (Xioctl(d.fd, VIDIOC_S_CTRL, &control) < 0) return fail("exposure: " + Errno());
  }
  d.converter = V4l2Converter::Create(d.fd, &message);
  if (!d.converter) return fail(message);
  spdlog::debug("{}: {}", d.name, V4l2ModeString(d.mode));
  // "mono8" for GREY, else "bgr8"; the driver's CLOCK_MONOTONIC buffer timestamps.
  source->set_format({d.name, d.mode.width, d.mode.height, d.mode.fps,
                      d.mode.fourcc == V4L2_PIX_FMT_GREY ? "mono8" : "bgr8", "host-monotonic"});
  return source;
}

const V4l2Mode& V4l2Source::mode() const { return impl_->mode; }
SourceStats V4l2Source::stats() const { return impl_->stats; }

bool V4l2Source::Start(std::string* error) {
  Impl& d = *impl_;
  if (d.streaming) return true;
  auto fail = [&](const std::string& what) {
    if (error) *error = d.name + ": " + what + ": " + Errno();
    d.Stop();
    return false;
  };
  v4l2_requestbuffers req{};
  req.count = d.options.num_buffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(d.fd, VIDIOC_REQBUFS, &req) < 0 || req.count < 2) return fail("VIDIOC_REQBUFS");
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    if (Xioctl(d.fd, VIDIOC_QUERYBUF, &buf) < 0) return fail("VIDIOC_QUERYBUF");
    void* start = mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, d.fd, buf.m.offset);
    if (start == MAP_FAILED) return fail("mmap");
    d.buffers.push_back({start, buf.length});
    if (Xioctl(d.fd, VIDIOC_QBUF, &buf) < 0) return fail("VIDIOC_QBUF");
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(d.fd, VIDIOC_STREAMON, &type) < 0) return fail("VIDIOC_STREAMON");
  d.streaming = true;
  d.stats = SourceStats();
  d.ids = FrameIdTracker(int64_t{1} << 32, 0);
  return true;
}

GrabStatus V4l2Source::Grab(int timeout_ms, Frame* frame, std::string* error) {
  Impl& d = *impl_;
  if (!d.streaming) return GrabStatus::kEnded;
  const int64_t deadline = MonotonicNowNs() + int64_t{timeout_ms} * 1000000;
  while (true) {
    const int left_ms = static_cast<int>((deadline - MonotonicNowNs()) / 1000000);
    if (left_ms <= 0) return GrabStatus::kTimeout;
    pollfd p{d.fd, POLLIN, 0};
    const int r = poll(&p, 1, left_ms);
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return GrabStatus::kTimeout;
    if (r < 0 || (p.revents & (POLLERR | POLLHUP | POLLNVAL))) {
      if (error) *error = d.name + ": device error (unplugged?)";
      return GrabStatus::kFailed;
    }
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(d.fd, VIDIOC_DQBUF, &buf) < 0) {
      if (errno == EAGAIN) continue;
      if (error)
        *error = d.name + ": VIDIOC_DQBUF: " + Errno() + (errno == ENODEV ? " (unplugged)" : "");
      return GrabStatus::kFailed;
    }
    const int64_t skipped = d.ids.Observe(buf.sequence);
    if (skipped > 0) d.stats.dropped += skipped;
    if (skipped >= 0) {
      d.stats.first_frame_id = d.ids.first_raw_id();
      d.stats.last_frame_id = d.ids.last_raw_id();
    }
    bool ok = skipped >= 0 && !(buf.flags & V4L2_BUF_FLAG_ERROR);
    std::string message;
    frame->image.release();  // never write into a buffer an earlier Frame may still share
    if (ok) {
      const uint8_t* data = static_cast<const uint8_t*>(d.buffers[buf.index].start);
      if (d.mode.fourcc == V4L2_PIX_FMT_GREY) {
        frame->image =
            cv::Mat(d.mode.height, d.mode.width, CV_8UC1, const_cast<uint8_t*>(data)).clone();
      } else {
        ok = d.converter->ToBgr(d.mode.fourcc, d.mode.width, d.mode.height, data, buf.bytesused,
                                &frame->image, &message);
      }
    }
    if (!ok && skipped >= 0) {
      d.stats.dropped += 1;
      d.stats.incomplete += 1;
      if (!message.empty()) spdlog::debug("{}: frame {}: {}", d.name, buf.sequence, message);
    }
    const int64_t ts_ns =
        int64_t{buf.timestamp.tv_sec} * 1000000000 + int64_t{buf.timestamp.tv_usec} * 1000;
    if (Xioctl(d.fd, VIDIOC_QBUF, &buf) < 0) {
      if (error) *error = d.name + ": VIDIOC_QBUF: " + Errno();
      return GrabStatus::kFailed;
    }
    if (!ok) continue;
    frame->host_timestamp_ns = MonotonicNowNs();
    frame->timestamp_ns = ts_ns > 0 ? ts_ns : frame->host_timestamp_ns;
    frame->frame_id = buf.sequence;
    frame->trigger_index = d.ids.last_sequence();
    frame->pixel_format = pixel_format();
    d.stats.delivered += 1;
    return GrabStatus::kOk;
  }
}

void V4l2Source::Stop() { impl_->Stop(); }

std::vector<CameraInfo> ListV4l2Cameras(bool with_modes) {
  std::vector<CameraInfo> cameras;
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev", ec))
    if (e.path().filename().string().rfind("video", 0) == 0) paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  for (const std::string& path : paths) {
    const int fd = open(path.c_str(), O_RDWR | O_NONBLOCK);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (Xioctl(fd, VIDIOC_QUERYCAP, &cap) == 0) {
      const uint32_t caps =
          (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
      if (caps & V4L2_CAP_VIDEO_CAPTURE) {
        CameraInfo info;
        info.kind = "v4l2";
        info.id = path;
        info.model = reinterpret_cast<const char*>(cap.card);
        info.serial = reinterpret_cast<const char*>(cap.bus_info);
        info.protocol = "V4L2";
        if (with_modes) {
          std::vector<V4l2Mode> modes;
          std::string message;
          EnumerateV4l2Modes(fd, &modes, &message);
          for (const V4l2Mode& m : modes) info.modes.push_back(V4l2ModeString(m));
        }
        cameras.push_back(std::move(info));
      }
    }
    close(fd);
  }
  return cameras;
}

}  // namespace mvcap
