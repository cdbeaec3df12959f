#include "capture/take_source.h"

#include <chrono>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "capture/take_reader.h"

namespace mvcap {

struct TakeSource::Impl {
  Take take;  // the one camera
  TakeSourceOptions options;
  std::unique_ptr<TakeReader> reader;
  SourceStats stats;
  int64_t next = 0;
  int64_t start_host_ns = 0;
  bool started = false;
};

TakeSource::TakeSource() : impl_(std::make_unique<Impl>()) {}
TakeSource::~TakeSource() = default;

std::unique_ptr<TakeSource> TakeSource::Open(const Take& take, int camera,
                                             const TakeSourceOptions& options, std::string* error) {
  options.Check();
  if (camera < 0 || camera >= static_cast<int>(take.cameras.size()))
    throw std::invalid_argument("TakeSource::Open: camera index " + std::to_string(camera));
  std::unique_ptr<TakeSource> source(new TakeSource());
  Impl& d = *source->impl_;
  d.options = options;
  d.take = take;
  d.take.cameras = {take.cameras[camera]};
  d.take.frame_count = take.cameras[camera].frames;
  if (static_cast<int64_t>(d.take.cameras[0].timestamps_ns.size()) < d.take.frame_count) {
    if (error)
      *error =
          take.dir + ": camera '" + take.cameras[camera].name + "': fewer timestamps than frames";
    return nullptr;
  }
  // Mono and Bayer takes come back as recorded, others as BGR; the clock is the take's
  // ("device", "host-monotonic", "synthetic", "frame-index").
  const TakeCamera& cam = d.take.cameras[0];
  const std::string& f = cam.pixel_format;
  source->set_format({cam.name, cam.width, cam.height, cam.fps,
                      (f == "mono8" || f.rfind("bayer_", 0) == 0) ? f : "bgr8", d.take.clock});
  return source;
}

bool TakeSource::Start(std::string* error) {
  Impl& d = *impl_;
  d.reader = TakeReader::Open(d.take, error);
  if (!d.reader) return false;
  d.stats = SourceStats();
  d.next = 0;
  d.start_host_ns = MonotonicNowNs();
  d.started = true;
  return true;
}

GrabStatus TakeSource::Grab(int timeout_ms, Frame* frame, std::string* error) {
  Impl& d = *impl_;
  if (!d.started || d.next >= d.take.frame_count) return GrabStatus::kEnded;
  const std::vector<int64_t>& ts = d.take.cameras[0].timestamps_ns;
  if (d.options.pace) {
    const int64_t due_ns = d.start_host_ns + (ts[d.next] - ts[0]);
    const int64_t wait_ns = due_ns - MonotonicNowNs();
    if (wait_ns > int64_t{timeout_ms} * 1000000) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return GrabStatus::kTimeout;
    }
    if (wait_ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
  }
  std::vector<cv::Mat> images;
  std::string message;
  if (!d.reader->Read(&images, &message)) {
    if (error)
      *error = message.empty() ? d.take.dir + ": camera '" + name() + "': ended early at frame " +
                                     std::to_string(d.next)
                               : message;
    d.started = false;
    return GrabStatus::kFailed;
  }
  frame->image.release();  // never write into a buffer an earlier Frame may still share
  if (pixel_format() != "bgr8" && images[0].channels() == 3) {
    cv::cvtColor(images[0], frame->image, cv::COLOR_BGR2GRAY);
  } else {
    frame->image = images[0];
  }
  frame->timestamp_ns = ts[d.next];
  frame->host_timestamp_ns = MonotonicNowNs();
  frame->frame_id = d.next;
  frame->trigger_index = d.next;
  frame->pixel_format = pixel_format();
  if (d.stats.first_frame_id < 0) d.stats.first_frame_id = d.next;
  d.stats.last_frame_id = d.next;
  d.stats.delivered += 1;
  ++d.next;
  return GrabStatus::kOk;
}

void TakeSource::Stop() {
  impl_->reader.reset();
  impl_->started = false;
}

SourceStats TakeSource::stats() const { return impl_->stats; }

}  // namespace mvcap
