#include "capture/recorder.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "capture/take.h"
#include "capture/video_writer.h"

namespace fs = std::filesystem;

namespace mvcap {

void RecorderOptions::Check() const {
  if (queue_capacity < 1) throw std::invalid_argument("RecorderOptions: queue_capacity < 1");
  if (block_timeout_ms < 0) throw std::invalid_argument("RecorderOptions: block_timeout_ms < 0");
  if (metadata_interval_ms < 10)
    throw std::invalid_argument("RecorderOptions: metadata_interval_ms < 10");
  if (mjpeg_quality < 1 || mjpeg_quality > 100)
    throw std::invalid_argument("RecorderOptions: mjpeg_quality must be in 1..100");
}

namespace {

struct CameraState {
  RecorderCamera info;
  std::string csv_path;
  std::unique_ptr<VideoWriter> writer;
  std::thread thread;
  // Queue and counters, under `mutex`.
  std::mutex mutex;
  std::condition_variable not_empty, not_full;
  std::deque<Frame> queue;
  RecorderCameraStats stats;  // `written` is updated under Recorder::Impl::meta_mutex too
  bool closing = false;
  bool failed = false;
  // Under Recorder::Impl::meta_mutex.
  FILE* csv = nullptr;
  std::vector<int64_t> timestamps_ns;
};

}  // namespace

struct Recorder::Impl {
  std::string dir;
  RecorderOptions options;
  std::string created;
  std::vector<std::unique_ptr<CameraState>> cameras;
  mutable std::mutex meta_mutex;
  std::thread meta_thread;
  std::mutex meta_wait_mutex;
  std::condition_variable meta_wake;
  bool meta_stop = false;
  bool closed = false;
  bool metadata_warned = false;

  ~Impl() {
    for (auto& c : cameras)
      if (c->csv) std::fclose(c->csv);
  }

  // Builds the take as it is now and writes take.json + timestamps; reopens the CSVs that
  // WriteTakeMetadata replaced. Called with meta_mutex held.
  bool WriteSnapshotLocked(bool final_write, std::string* error) {
    Take take;
    take.dir = dir;
    take.source = options.source;
    take.created = created;
    take.clock = options.clock;
    int64_t span = 0;
    std::vector<RecorderCameraStats> counts;
    for (auto& c : cameras) {
      std::lock_guard<std::mutex> lock(c->mutex);
      counts.push_back(c->stats);
      span = std::max(span, c->stats.written + c->stats.dropped());
    }
    take.frame_count = span;
    for (size_t i = 0; i < cameras.size(); ++i) {
      const CameraState& c = *cameras[i];
      TakeCamera cam;
      cam.name = c.info.name;
      cam.width = c.info.width;
      cam.height = c.info.height;
      cam.fps = c.info.fps;
      cam.pixel_format = c.info.pixel_format;
      cam.video = c.info.name + ".mkv";
      cam.frames = counts[i].written;
      cam.dropped = counts[i].dropped();
      // A camera whose recording ends before the take's last frame index stopped early: it was
      // unplugged or failed, or (in a snapshot) the take may be cut here by a crash.
      cam.stopped = counts[i].stopped || cam.frames + cam.dropped < span;
      if (final_write && cam.stopped && !counts[i].stopped)
        spdlog::warn("{}: recorded {} frames + {} dropped of the take's {}: marked stopped",
                     cam.name, cam.frames, cam.dropped, span);
      cam.timestamps_ns = c.timestamps_ns;
      take.cameras.push_back(std::move(cam));
    }
    // A camera that recorded nothing has a video no reader opens: the final take.json leaves it
    // out (unless no camera recorded anything) and says so in the log.
    if (final_write) {
      std::vector<TakeCamera> kept;
      for (TakeCamera& cam : take.cameras)
        if (cam.frames > 0)
          kept.push_back(std::move(cam));
        else
          spdlog::error("{}: recorded no frame ({} dropped): left out of take.json", cam.name,
                        cam.dropped);
      if (!kept.empty()) take.cameras = std::move(kept);
    }
    for (auto& c : cameras) {
      if (c->csv) std::fclose(c->csv);
      c->csv = nullptr;
    }
    std::string message;
    const bool ok = WriteTakeMetadata(take, &message);
    for (auto& c : cameras) {
      c->csv = std::fopen(c->csv_path.c_str(), "a");
      if (!c->csv && ok) message = c->csv_path + ": cannot reopen timestamps for appending";
    }
    if (!ok) {
      if (error) *error = message;
      if (!metadata_warned) spdlog::error("take.json not updated: {}", message);
      metadata_warned = true;
    }
    return ok;
  }

  void EncoderLoop(CameraState* c) {
    while (true) {
      Frame frame;
      {
        std::unique_lock<std::mutex> lock(c->mutex);
        c->not_empty.wait(lock, [&] { return !c->queue.empty() || c->closing; });
        if (c->queue.empty()) return;  // closing and drained
        frame = std::move(c->queue.front());
        c->queue.pop_front();
        c->stats.queue_depth = static_cast<int>(c->queue.size());
      }
      c->not_full.notify_one();
      std::string message;
      bool ok = false;
      {
        std::lock_guard<std::mutex> lock(c->mutex);
        if (c->failed) {
          c->stats.dropped_writer += 1;
          continue;
        }
      }
      ok = c->writer->Write(frame.image, frame.timestamp_ns, &message);
      if (!ok) {
        spdlog::error("{}: recording stopped: {}", c->info.name, message);
        std::lock_guard<std::mutex> lock(c->mutex);
        c->failed = true;
        c->stats.error = message;
        c->stats.dropped_writer += 1;
        continue;
      }
      std::lock_guard<std::mutex> meta_lock(meta_mutex);
      if (c->csv) {
        std::fprintf(c->csv, "%zu,%lld\n", c->timestamps_ns.size(),
                     static_cast<long long>(frame.timestamp_ns));
        std::fflush(c->csv);
      }
      c->timestamps_ns.push_back(frame.timestamp_ns);
      std::lock_guard<std::mutex> lock(c->mutex);
      c->stats.written += 1;
    }
  }

  void MetadataLoop() {
    std::unique_lock<std::mutex> lock(meta_wait_mutex);
    while (!meta_stop) {
      meta_wake.wait_for(lock, std::chrono::milliseconds(options.metadata_interval_ms));
      if (meta_stop) break;
      lock.unlock();
      {
        std::lock_guard<std::mutex> meta_lock(meta_mutex);
        WriteSnapshotLocked(false, nullptr);
      }
      lock.lock();
    }
  }
};

Recorder::Recorder() : impl_(std::make_unique<Impl>()) {}

Recorder::~Recorder() {
  if (impl_ && !impl_->closed) Close(nullptr);
}

const std::string& Recorder::dir() const { return impl_->dir; }

std::unique_ptr<Recorder> Recorder::Open(const std::string& dir,
                                         const std::vector<RecorderCamera>& cameras,
                                         const RecorderOptions& options, std::string* error) {
  options.Check();
  if (cameras.empty()) throw std::invalid_argument("Recorder::Open: no cameras");
  std::set<std::string> names;
  for (const RecorderCamera& c : cameras) {
    if (c.name.empty() || !names.insert(c.name).second)
      throw std::invalid_argument("Recorder::Open: empty or duplicated camera name '" + c.name +
                                  "'");
    if (c.width <= 0 || c.height <= 0 || !(c.fps > 0))
      throw std::invalid_argument("Recorder::Open: camera '" + c.name + "' has no size or fps");
  }
  std::error_code ec;
  if (fs::exists(fs::path(dir) / "take.json") && !options.overwrite) {
    if (error) *error = dir + ": already holds a take (take.json); choose another folder";
    return nullptr;
  }
  fs::create_directories(fs::path(dir) / "timestamps", ec);
  if (ec) {
    if (error) *error = dir + ": cannot create take folder: " + ec.message();
    return nullptr;
  }
  std::unique_ptr<Recorder> recorder(new Recorder());
  Impl& d = *recorder->impl_;
  d.dir = dir;
  d.options = options;
  d.created = NowIso8601Utc();
  VideoWriterOptions video_options;
  video_options.codec = options.codec;
  video_options.mjpeg_quality = options.mjpeg_quality;
  for (const RecorderCamera& info : cameras) {
    auto c = std::make_unique<CameraState>();
    c->info = info;
    c->csv_path = (fs::path(dir) / "timestamps" / (info.name + ".csv")).string();
    video_options.fps = info.fps;
    c->writer = VideoWriter::Open((fs::path(dir) / (info.name + ".mkv")).string(), info.width,
                                  info.height, info.pixel_format, video_options, error);
    if (!c->writer) {
      d.closed = true;
      return nullptr;
    }
    d.cameras.push_back(std::move(c));
  }
  {
    std::lock_guard<std::mutex> lock(d.meta_mutex);
    if (!d.WriteSnapshotLocked(false, error)) {
      d.closed = true;
      return nullptr;
    }
  }
  for (auto& c : d.cameras) c->thread = std::thread(&Impl::EncoderLoop, &d, c.get());
  d.meta_thread = std::thread(&Impl::MetadataLoop, &d);
  return recorder;
}

bool Recorder::Push(int camera, const Frame& frame) {
  if (camera < 0 || camera >= static_cast<int>(impl_->cameras.size()))
    throw std::invalid_argument("Recorder::Push: camera index " + std::to_string(camera));
  CameraState& c = *impl_->cameras[camera];
  const int type = c.info.pixel_format == "bgr8" ? CV_8UC3 : CV_8UC1;
  if (frame.image.rows != c.info.height || frame.image.cols != c.info.width ||
      frame.image.type() != type)
    throw std::invalid_argument("Recorder::Push: camera '" + c.info.name +
                                "': image size or type differs from the camera's");
  std::unique_lock<std::mutex> lock(c.mutex);
  if (c.failed || c.closing) {
    c.stats.dropped_writer += 1;
    return false;
  }
  const size_t capacity = static_cast<size_t>(impl_->options.queue_capacity);
  if (c.queue.size() >= capacity) {
    if (impl_->options.policy == QueueFullPolicy::kBlock) {
      c.not_full.wait_for(lock, std::chrono::milliseconds(impl_->options.block_timeout_ms),
                          [&] { return c.queue.size() < capacity || c.failed || c.closing; });
    }
    if (c.queue.size() >= capacity || c.failed || c.closing) {
      c.stats.dropped_queue += 1;
      return false;
    }
  }
  c.queue.push_back(frame);
  c.stats.queue_depth = static_cast<int>(c.queue.size());
  c.stats.max_queue_depth = std::max(c.stats.max_queue_depth, c.stats.queue_depth);
  lock.unlock();
  c.not_empty.notify_one();
  return true;
}

void Recorder::CountDropped(int camera, int64_t n) {
  if (camera < 0 || camera >= static_cast<int>(impl_->cameras.size()) || n < 0)
    throw std::invalid_argument("Recorder::CountDropped: camera " + std::to_string(camera) +
                                ", n " + std::to_string(n));
  CameraState& c = *impl_->cameras[camera];
  std::lock_guard<std::mutex> lock(c.mutex);
  c.stats.dropped_source += n;
}

void Recorder::MarkStopped(int camera) {
  if (camera < 0 || camera >= static_cast<int>(impl_->cameras.size()))
    throw std::invalid_argument("Recorder::MarkStopped: camera " + std::to_string(camera));
  CameraState& c = *impl_->cameras[camera];
  std::lock_guard<std::mutex> lock(c.mutex);
  c.stats.stopped = true;
}

std::vector<RecorderCameraStats> Recorder::stats() const {
  std::vector<RecorderCameraStats> out;
  for (const auto& c : impl_->cameras) {
    std::lock_guard<std::mutex> lock(c->mutex);
    out.push_back(c->stats);
  }
  return out;
}

bool Recorder::Close(std::string* error) {
  Impl& d = *impl_;
  if (d.closed) return true;
  d.closed = true;
  for (auto& c : d.cameras) {
    {
      std::lock_guard<std::mutex> lock(c->mutex);
      c->closing = true;
    }
    c->not_empty.notify_all();
    c->not_full.notify_all();
  }
  bool ok = true;
  std::string first_error;
  for (auto& c : d.cameras) {
    if (c->thread.joinable()) c->thread.join();
    std::string message;
    if (!c->writer->Close(&message)) {
      spdlog::error("{}: {}", c->info.name, message);
      if (ok) first_error = message;
      ok = false;
    }
    std::lock_guard<std::mutex> lock(c->mutex);
    if (!c->stats.error.empty() && ok) {
      first_error = c->info.name + ": " + c->stats.error;
      ok = false;
    }
  }
  {
    std::lock_guard<std::mutex> lock(d.meta_wait_mutex);
    d.meta_stop = true;
  }
  d.meta_wake.notify_all();
  if (d.meta_thread.joinable()) d.meta_thread.join();
  std::string message;
  {
    std::lock_guard<std::mutex> lock(d.meta_mutex);
    if (!d.WriteSnapshotLocked(true, &message)) {
      if (ok) first_error = message;
      ok = false;
    }
    for (auto& c : d.cameras) {
      if (c->csv) std::fclose(c->csv);
      c->csv = nullptr;
    }
  }
  if (!ok && error) *error = first_error;
  return ok;
}

}  // namespace mvcap
