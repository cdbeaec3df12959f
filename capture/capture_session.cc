#include "capture/capture_session.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "capture/recorder.h"
#include "capture/software_trigger.h"

namespace mvcap {

void CaptureOptions::Check() const {
  if (frames < 0) throw std::invalid_argument("CaptureOptions: frames < 0");
  if (frames == 0 && !(seconds > 0))
    throw std::invalid_argument("CaptureOptions: give frames > 0 or seconds > 0");
  if (trigger == TriggerMode::kSoftware && !(trigger_rate_hz > 0))
    throw std::invalid_argument("CaptureOptions: trigger_rate_hz must be > 0");
  if (grab_timeout_ms < 1) throw std::invalid_argument("CaptureOptions: grab_timeout_ms < 1");
  if (end_grace_ms < 0) throw std::invalid_argument("CaptureOptions: end_grace_ms < 0");
  if (status_interval_ms < 10) throw std::invalid_argument("CaptureOptions: status_interval_ms < 10");
  if (preview_every < 0) throw std::invalid_argument("CaptureOptions: preview_every < 0");
  if (preview_every > 0 && preview_path.empty())
    throw std::invalid_argument("CaptureOptions: preview_every needs preview_path");
  if (preview_tile_width < 16) throw std::invalid_argument("CaptureOptions: preview_tile_width < 16");
  sync.Check();
}

std::string CaptureSummary::BriefReport() const {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof(line), "capture: %s, %.1f s, CPU %.1f s (%.0f%% of one core)%s\n",
                termination.c_str(), wall_s, cpu_s, wall_s > 0 ? 100 * cpu_s / wall_s : 0.0,
                ok ? "" : " [NOT OK]");
  out << line;
  for (const CaptureCameraSummary& c : cameras) {
    std::snprintf(line, sizeof(line),
                  "  %-12s span %6lld  written %6lld  dropped %5lld (source %lld, queue %lld; incomplete %lld, underruns %lld; resend "
                  "requests %lld, resent packets %lld)  %.2f fps of %.2f sent%s%s\n",
                  c.name.c_str(), static_cast<long long>(c.span), static_cast<long long>(c.written),
                  static_cast<long long>(c.dropped), static_cast<long long>(c.dropped_source),
                  static_cast<long long>(c.dropped_queue), static_cast<long long>(c.source_incomplete),
                  static_cast<long long>(c.source_underruns), static_cast<long long>(c.resend_requests), static_cast<long long>(c.resent_packets), c.achieved_fps, c.sent_fps,
                  c.stopped ? "  STOPPED: " : "", c.stopped ? c.error.c_str() : "");
    out << line;
  }
  std::snprintf(line, sizeof(line), "  framesets %lld (%lld complete), skew mean %.3f ms, max %.3f ms\n",
                static_cast<long long>(sync.framesets), static_cast<long long>(sync.complete_framesets),
                sync.mean_skew_ns / 1e6, sync.max_skew_ns / 1e6);
  out << line;
  if (!error.empty()) out << "  error: " << error << "\n";
  return out.str();
}

namespace {

double CpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_utime.tv_usec / 1e6 + usage.ru_stime.tv_sec +
         usage.ru_stime.tv_usec / 1e6;
}

struct Worker {
  FrameSource* source = nullptr;
  int index = 0;
  int64_t target = 0;  // N
  std::thread thread;
  std::atomic<bool> done{false};
  std::mutex mutex;  // guards the fields below
  int64_t base = -1, last_k = -1, delivered = 0, gap_dropped = 0, interval_delivered = 0;
  int64_t first_ts = 0, last_ts = 0, first_host_ns = 0, last_host_ns = 0;
  bool stopped = false;
  std::string error;
};

void WritePreview(const FrameSet& set, const std::vector<FrameSource*>& sources, int tile_width,
                  const std::string& path) {
  const int n = static_cast<int>(set.frames.size());
  const int cols = static_cast<int>(std::ceil(std::sqrt(n)));
  const int rows = (n + cols - 1) / cols;
  const int tile_height = std::max(1, tile_width * sources[0]->height() / std::max(1, sources[0]->width()));
  cv::Mat mosaic(rows * tile_height, cols * tile_width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int c = 0; c < n; ++c) {
    cv::Mat tile = mosaic(cv::Rect((c % cols) * tile_width, (c / cols) * tile_height, tile_width,
                                   tile_height));
    if (set.present[c] && !set.frames[c].image.empty()) {
      cv::Mat bgr;
      if (set.frames[c].image.channels() == 1)
        cv::cvtColor(set.frames[c].image, bgr, cv::COLOR_GRAY2BGR);
      else
        bgr = set.frames[c].image;
      cv::resize(bgr, tile, tile.size(), 0, 0, cv::INTER_AREA);
    }
    cv::putText(tile, sources[c]->name() + (set.present[c] ? "" : " (missing)"), {6, 20},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 255, 0), 1);
  }
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + ".png";
  if (cv::imwrite(tmp, mosaic)) std::rename(tmp.c_str(), path.c_str());
}

}  // namespace

CaptureSummary RunCapture(const std::vector<FrameSource*>& sources, Recorder* recorder,
                          const CaptureOptions& options,
                          const std::function<void(const std::vector<CaptureCameraStatus>&)>& on_status,
                          const std::atomic<bool>* interrupt) {
  options.Check();
  if (sources.empty()) throw std::invalid_argument("RunCapture: no sources");
  CaptureSummary summary;
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  const int n = static_cast<int>(sources.size());

  std::vector<std::unique_ptr<Worker>> workers;
  for (int c = 0; c < n; ++c) {
    auto w = std::make_unique<Worker>();
    w->source = sources[c];
    w->index = c;
    const double fps = options.trigger == TriggerMode::kSoftware ? options.trigger_rate_hz
                                                                 : sources[c]->fps();
    w->target = options.frames > 0 ? options.frames
                                   : std::max<int64_t>(1, std::llround(options.seconds * fps));
    workers.push_back(std::move(w));
  }
  // Start every source; a source that fails to start ends the run before anything is recorded.
  int started = 0;
  for (; started < n; ++started) {
    std::string error;
    if (!sources[started]->Start(&error)) {
      summary.termination = "start failed";
      summary.error = error;
      break;
    }
  }
  if (started < n) {
    for (int c = 0; c < started; ++c) sources[c]->Stop();
    if (recorder) recorder->Close(nullptr);
    return summary;
  }

  std::atomic<bool> stop_all{false};
  std::string stop_reason;
  std::mutex sync_mutex;
  Synchronizer sync(n, options.sync);
  // Software trigger: the last trigger's time plus grace, after which missing frames are drops.
  SoftwareTriggerClock trigger_clock;
  std::atomic<int64_t> trigger_end_ns{INT64_MAX};  // set when the last trigger was fired
  std::atomic<int> lost_camera{-1};

  auto worker_loop = [&](Worker* w) {
    while (!stop_all.load()) {
      Frame frame;  // fresh each time: the previous one's image is queued in the recorder
      std::string error;
      const GrabStatus status = w->source->Grab(options.grab_timeout_ms, &frame, &error);
      if (status == GrabStatus::kOk) {
        std::unique_lock<std::mutex> lock(w->mutex);
        if (w->base < 0) w->base = frame.trigger_index;
        const int64_t k = frame.trigger_index - w->base;
        if (k <= w->last_k) continue;  // cannot happen with a tracker; be safe
        const int64_t upto = std::min(k, w->target);
        const int64_t gap = upto - w->last_k - 1;
        if (gap > 0) {
          w->gap_dropped += gap;
          if (recorder) recorder->CountDropped(w->index, gap);
        }
        if (k >= w->target) {  // beyond the take: the missing tail is counted above
          w->last_k = w->target - 1;
          break;
        }
        w->last_k = k;
        w->delivered += 1;
        w->interval_delivered += 1;
        if (w->delivered == 1) {
          w->first_ts = frame.timestamp_ns;
          w->first_host_ns = frame.host_timestamp_ns;
        }
        w->last_ts = frame.timestamp_ns;
        w->last_host_ns = frame.host_timestamp_ns;
        lock.unlock();
        if (recorder) recorder->Push(w->index, frame);
        {
          std::lock_guard<std::mutex> sync_lock(sync_mutex);
          sync.Push(w->index, frame);
        }
        if (k == w->target - 1) break;
        continue;
      }
      if (status == GrabStatus::kTimeout) {
        // Free-running and hardware-triggered cameras record until their last index or until
        // the source reports them failed (its stall timeout); a slow camera just takes longer.
        // Software-triggered ones: after the last trigger (+ grace) the missing tail is dropped.
        if (options.trigger != TriggerMode::kSoftware || !trigger_clock.done() ||
            MonotonicNowNs() < trigger_end_ns.load())
          continue;
        std::lock_guard<std::mutex> lock(w->mutex);
        const int64_t tail = w->target - 1 - w->last_k;  // triggered, never arrived
        if (tail > 0) {
          w->gap_dropped += tail;
          if (recorder) recorder->CountDropped(w->index, tail);
        }
        w->last_k = w->target - 1;
        break;
      }
      // kEnded or kFailed: the camera stopped.
      spdlog::error("{}: stopped: {}", w->source->name(),
                    error.empty() ? GrabStatusName(status) : error);
      {
        std::lock_guard<std::mutex> lock(w->mutex);
        w->stopped = true;
        w->error = error.empty() ? std::string(GrabStatusName(status)) : error;
      }
      if (recorder) recorder->MarkStopped(w->index);
      int expected = -1;
      lost_camera.compare_exchange_strong(expected, w->index);
      if (options.stop_on_camera_loss) stop_all = true;
      break;
    }
    w->done = true;
  };
  for (auto& w : workers) w->thread = std::thread(worker_loop, w.get());
  if (options.trigger == TriggerMode::kSoftware) {
    int64_t max_target = 0;
    for (const auto& w : workers) max_target = std::max(max_target, w->target);
    trigger_clock.Start(sources, options.trigger_rate_hz, max_target);
  }

  auto collect = [&](double interval_s) {
    std::vector<CaptureCameraStatus> status(n);
    std::vector<RecorderCameraStats> rec;
    if (recorder) rec = recorder->stats();
    std::lock_guard<std::mutex> sync_lock(sync_mutex);
    for (int c = 0; c < n; ++c) {
      Worker& w = *workers[c];
      std::lock_guard<std::mutex> lock(w.mutex);
      CaptureCameraStatus& s = status[c];
      s.name = w.source->name();
      s.fps = interval_s > 0 ? w.interval_delivered / interval_s : 0;
      w.interval_delivered = 0;
      s.delivered = w.delivered;
      s.written = recorder ? rec[c].written : 0;
      s.dropped = recorder ? rec[c].dropped() : w.gap_dropped;
      s.queue_depth = recorder ? rec[c].queue_depth : 0;
      s.offset_ns = sync.stats().cameras[c].offset_ns;
      s.stopped = w.stopped;
      s.error = w.error;
    }
    return status;
  };

  auto last_status = std::chrono::steady_clock::now();
  int64_t sets_seen = 0;
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    bool all_done = true;
    for (const auto& w : workers) all_done = all_done && w->done.load();
    {
      FrameSet set;
      std::unique_lock<std::mutex> sync_lock(sync_mutex);
      while (sync.Pop(&set)) {
        ++sets_seen;
        if (options.preview_every > 0 && sets_seen % options.preview_every == 0) {
          FrameSet copy = set;
          sync_lock.unlock();
          WritePreview(copy, sources, options.preview_tile_width, options.preview_path);
          sync_lock.lock();
        }
      }
    }
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_status).count();
    if (on_status && since * 1000 >= options.status_interval_ms) {
      on_status(collect(since));
      last_status = now;
    }
    if (options.trigger == TriggerMode::kSoftware && trigger_clock.done() &&
        trigger_end_ns.load() == INT64_MAX)
      trigger_end_ns = MonotonicNowNs() + int64_t{options.end_grace_ms} * 1000000;
    if (interrupt && interrupt->load() && !stop_all.load()) {
      stop_reason = "interrupted";
      stop_all = true;
    }
    if (all_done) break;
  }
  for (auto& w : workers) w->thread.join();
  trigger_clock.Stop();
  for (FrameSource* s : sources) s->Stop();
  {
    std::lock_guard<std::mutex> sync_lock(sync_mutex);
    sync.Flush();
    FrameSet set;
    while (sync.Pop(&set)) {
    }
    summary.sync = sync.stats();
  }
  std::string close_error;
  const bool recorder_ok = recorder ? recorder->Close(&close_error) : true;
  std::vector<RecorderCameraStats> rec;
  if (recorder) rec = recorder->stats();

  summary.ok = recorder_ok && stop_reason.empty();
  for (int c = 0; c < n; ++c) {
    Worker& w = *workers[c];
    CaptureCameraSummary s;
    s.name = w.source->name();
    s.span = w.last_k + 1;
    s.delivered = w.delivered;
    s.written = recorder ? rec[c].written : 0;
    s.dropped = recorder ? rec[c].dropped() : w.gap_dropped;
    s.dropped_source = recorder ? rec[c].dropped_source : w.gap_dropped;
    s.dropped_queue = recorder ? rec[c].dropped_queue : 0;
    s.dropped_writer = recorder ? rec[c].dropped_writer : 0;
    const SourceStats source_stats = w.source->stats();
    s.source_incomplete = source_stats.incomplete;
    s.source_underruns = source_stats.underruns;
    s.resend_requests = source_stats.resend_requests;
    s.resent_packets = source_stats.resent_packets;
    s.first_timestamp_ns = w.first_ts;
    s.last_timestamp_ns = w.last_ts;
    s.achieved_fps = w.delivered > 1 && w.last_host_ns > w.first_host_ns
                         ? (w.delivered - 1) * 1e9 / static_cast<double>(w.last_host_ns - w.first_host_ns)
                         : 0;
    s.sent_fps = s.span > 1 && w.last_host_ns > w.first_host_ns
                     ? (s.span - 1) * 1e9 / static_cast<double>(w.last_host_ns - w.first_host_ns)
                     : 0;
    s.stopped = w.stopped;
    s.error = w.error;
    if (s.stopped || s.span != w.target) summary.ok = false;
    if (s.stopped && summary.error.empty()) summary.error = s.error;
    summary.cameras.push_back(s);
  }
  if (!close_error.empty() && summary.error.empty()) summary.error = close_error;
  if (!stop_reason.empty())
    summary.termination = stop_reason;
  else if (lost_camera.load() >= 0)
    summary.termination = options.stop_on_camera_loss ? "camera lost (take ended)"
                                                      : "camera lost (others recorded to the end)";
  else
    summary.termination = "frames reached";
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  summary.cpu_s = CpuSeconds() - cpu_start;
  return summary;
}

}  // namespace mvcap
