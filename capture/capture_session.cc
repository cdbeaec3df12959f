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
#include "core/atomic_file.h"
#include "core/clock.h"

namespace mvcap {

void CaptureOptions::Check() const {
  if (frames < 0) throw std::invalid_argument("CaptureOptions: frames < 0");
  if (frames == 0 && !(seconds > 0))
    throw std::invalid_argument("CaptureOptions: give frames > 0 or seconds > 0");
  if (trigger == TriggerMode::kSoftware && !(trigger_rate_hz > 0))
    throw std::invalid_argument("CaptureOptions: trigger_rate_hz must be > 0");
  if (grab_timeout_ms < 1) throw std::invalid_argument("CaptureOptions: grab_timeout_ms < 1");
  if (end_grace_ms < 0) throw std::invalid_argument("CaptureOptions: end_grace_ms < 0");
  if (status_interval_ms < 10)
    throw std::invalid_argument("CaptureOptions: status_interval_ms < 10");
  if (preview_every < 0) throw std::invalid_argument("CaptureOptions: preview_every < 0");
  if (preview_every > 0 && preview_path.empty())
    throw std::invalid_argument("CaptureOptions: preview_every needs preview_path");
  if (preview_tile_width < 16)
    throw std::invalid_argument("CaptureOptions: preview_tile_width < 16");
  sync.Check();
}

const char* TerminationName(CaptureTermination t) {
  switch (t) {
    case CaptureTermination::kNotRun:
      return "not run";
    case CaptureTermination::kStartFailed:
      return "start failed";
    case CaptureTermination::kFramesReached:
      return "frames reached";
    case CaptureTermination::kInterrupted:
      return "interrupted";
    case CaptureTermination::kCameraLostTakeEnded:
      return "camera lost (take ended)";
    case CaptureTermination::kCameraLost:
      return "camera lost (others recorded to the end)";
  }
  return "?";
}

std::string CaptureSummary::BriefReport() const {
  std::ostringstream out;
  char line[512];
  std::snprintf(line, sizeof(line), "capture: %s, %.1f s, CPU %.1f s (%.0f%% of one core)%s\n",
                TerminationName(termination), wall_s, cpu_s,
                wall_s > 0 ? 100 * cpu_s / wall_s : 0.0, ok ? "" : " [NOT OK]");
  out << line;
  for (const CaptureCameraSummary& c : cameras) {
    std::snprintf(
        line, sizeof(line),
        "  %-12s span %6lld  written %6lld  dropped %5lld (source %lld, queue %lld; incomplete "
        "%lld, underruns %lld; resend "
        "requests %lld, resent packets %lld)  %.2f fps of %.2f sent%s%s\n",
        c.name.c_str(), static_cast<long long>(c.span), static_cast<long long>(c.written),
        static_cast<long long>(c.dropped), static_cast<long long>(c.dropped_source),
        static_cast<long long>(c.dropped_queue), static_cast<long long>(c.source_incomplete),
        static_cast<long long>(c.source_underruns), static_cast<long long>(c.resend_requests),
        static_cast<long long>(c.resent_packets), c.achieved_fps, c.sent_fps,
        c.stopped ? "  STOPPED: " : "", c.stopped ? c.error.c_str() : "");
    out << line;
  }
  std::snprintf(
      line, sizeof(line), "  framesets %lld (%lld complete), skew mean %.3f ms, max %.3f ms\n",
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
  const int tile_height =
      std::max(1, tile_width * sources[0]->height() / std::max(1, sources[0]->width()));
  cv::Mat mosaic(rows * tile_height, cols * tile_width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int c = 0; c < n; ++c) {
    cv::Mat tile = mosaic(
        cv::Rect((c % cols) * tile_width, (c / cols) * tile_height, tile_width, tile_height));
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
  const std::string tmp = TemporaryPathKeepingExtension(path);
  if (cv::imwrite(tmp, mosaic)) std::rename(tmp.c_str(), path.c_str());
}

/// One worker per camera, each with its frame target N: options.frames, or options.seconds at
/// the trigger rate (software trigger) or the camera's frame rate.
std::vector<std::unique_ptr<Worker>> MakeWorkers(const std::vector<FrameSource*>& sources,
                                                 const CaptureOptions& options) {
  std::vector<std::unique_ptr<Worker>> workers;
  for (int c = 0; c < static_cast<int>(sources.size()); ++c) {
    auto w = std::make_unique<Worker>();
    w->source = sources[c];
    w->index = c;
    const double fps =
        options.trigger == TriggerMode::kSoftware ? options.trigger_rate_hz : sources[c]->fps();
    w->target = options.frames > 0 ? options.frames
                                   : std::max<int64_t>(1, std::llround(options.seconds * fps));
    workers.push_back(std::move(w));
  }
  return workers;
}

/// Prepares every source, then starts every source: no camera streams while another one's
/// stream is being set up (FrameSource::Prepare). A source that fails to prepare or start ends
/// the run before anything is recorded: every source is stopped, the recorder closed, and
/// `summary` says why; returns false.
bool StartSources(const std::vector<FrameSource*>& sources, Recorder* recorder,
                  CaptureSummary* summary) {
  std::string error;
  bool ok = true;
  for (FrameSource* source : sources) ok = ok && source->Prepare(&error);
  for (FrameSource* source : sources) ok = ok && source->Start(&error);
  if (ok) return true;
  summary->termination = CaptureTermination::kStartFailed;
  summary->error = error;
  for (FrameSource* source : sources) source->Stop();
  if (recorder) recorder->Close(nullptr);
  return false;
}

/// The shared state of one capture run once every source has started: the worker threads that
/// grab frames, the synchronizer that groups them, the software trigger, and the stop flags.
class CaptureRun {
 public:
  CaptureRun(const std::vector<FrameSource*>& sources, Recorder* recorder,
             const CaptureOptions& options)
      : sources_(sources),
        recorder_(recorder),
        options_(options),
        n_(static_cast<int>(sources.size())),
        workers_(MakeWorkers(sources, options)),
        sync_(n_, options.sync) {}

  /// Starts one grabbing thread per camera, then the software trigger (if any).
  void StartWorkers() {
    for (auto& w : workers_) w->thread = std::thread(&CaptureRun::WorkerLoop, this, w.get());
    if (options_.trigger != TriggerMode::kSoftware) return;
    int64_t max_target = 0;
    for (const auto& w : workers_) max_target = std::max(max_target, w->target);
    trigger_clock_.Start(sources_, options_.trigger_rate_hz, max_target);
  }

  /// The calling thread's loop until every worker is done: pops frame sets (writing the
  /// preview), reports status every status_interval_ms, arms the software trigger's end and
  /// turns `interrupt` into a clean stop.
  void Supervise(const std::function<void(const std::vector<CaptureCameraStatus>&)>& on_status,
                 const std::atomic<bool>* interrupt) {
    auto last_status = SteadyClock::now();
    int64_t sets_seen = 0;
    while (true) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      bool all_done = true;
      for (const auto& w : workers_) all_done = all_done && w->done.load();
      PopFrameSets(&sets_seen);
      const auto now = SteadyClock::now();
      const double since = Seconds(last_status, now);
      if (on_status && since * 1000 >= options_.status_interval_ms) {
        on_status(CollectStatus(since));
        last_status = now;
      }
      if (options_.trigger == TriggerMode::kSoftware && trigger_clock_.done() &&
          trigger_end_ns_.load() == INT64_MAX)
        trigger_end_ns_ = MonotonicNowNs() + int64_t{options_.end_grace_ms} * 1000000;
      if (interrupt && interrupt->load() && !stop_all_.load()) {
        interrupted_ = true;
        stop_all_ = true;
      }
      if (all_done) break;
    }
  }

  /// Joins the workers, stops the trigger and the sources, flushes the synchronizer into
  /// summary->sync, closes the recorder and fills in the per-camera summaries and termination.
  void Finish(CaptureSummary* summary) {
    for (auto& w : workers_) w->thread.join();
    trigger_clock_.Stop();
    for (FrameSource* s : sources_) s->Stop();
    {
      std::lock_guard<std::mutex> sync_lock(sync_mutex_);
      sync_.Flush();
      FrameSet set;
      while (sync_.Pop(&set)) {
      }
      summary->sync = sync_.stats();
    }
    std::string close_error;
    const bool recorder_ok = recorder_ ? recorder_->Close(&close_error) : true;
    std::vector<RecorderCameraStats> rec;
    if (recorder_) rec = recorder_->stats();
    summary->ok = recorder_ok && !interrupted_;
    for (int c = 0; c < n_; ++c) {
      const CaptureCameraSummary s = SummarizeCamera(*workers_[c], recorder_ ? &rec[c] : nullptr);
      if (s.stopped || s.span != workers_[c]->target) summary->ok = false;
      if (s.stopped && summary->error.empty()) summary->error = s.error;
      summary->cameras.push_back(s);
    }
    if (!close_error.empty() && summary->error.empty()) summary->error = close_error;
    summary->termination = Termination();
  }

 private:
  /// One camera's thread: grabs until its last frame index, the end of the take, or its stop.
  void WorkerLoop(Worker* w) {
    while (!stop_all_.load()) {
      Frame frame;  // fresh each time: the previous one's image is queued in the recorder
      std::string error;
      const GrabStatus status = w->source->Grab(options_.grab_timeout_ms, &frame, &error);
      bool keep_going = false;
      if (status == GrabStatus::kOk)
        keep_going = TakeFrame(w, frame);
      else if (status == GrabStatus::kTimeout)
        keep_going = KeepWaiting(w);
      else
        MarkStopped(w, status, error);  // kEnded or kFailed: the camera stopped
      if (!keep_going) break;
    }
    w->done = true;
  }

  /// Places a grabbed frame at its index k (trigger index relative to the first), counting the
  /// gap before it as dropped, and passes it to the recorder and the synchronizer. False when
  /// the camera is done (its last index, or beyond the take).
  bool TakeFrame(Worker* w, const Frame& frame) {
    std::unique_lock<std::mutex> lock(w->mutex);
    if (w->base < 0) w->base = frame.trigger_index;
    const int64_t k = frame.trigger_index - w->base;
    if (k <= w->last_k) return true;  // cannot happen with a tracker; be safe
    const int64_t upto = std::min(k, w->target);
    const int64_t gap = upto - w->last_k - 1;
    if (gap > 0) {
      w->gap_dropped += gap;
      if (recorder_) recorder_->CountDropped(w->index, gap);
    }
    if (k >= w->target) {  // beyond the take: the missing tail is counted above
      w->last_k = w->target - 1;
      return false;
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
    if (recorder_) recorder_->Push(w->index, frame);
    {
      std::lock_guard<std::mutex> sync_lock(sync_mutex_);
      sync_.Push(w->index, frame);
    }
    return k != w->target - 1;
  }

  /// After a grab timeout: free-running and hardware-triggered cameras record until their last
  /// index or until the source reports them failed (its stall timeout); a slow camera just takes
  /// longer. Software-triggered ones: after the last trigger (+ grace) the missing tail is
  /// dropped and the camera is done (false).
  bool KeepWaiting(Worker* w) {
    if (options_.trigger != TriggerMode::kSoftware || !trigger_clock_.done() ||
        MonotonicNowNs() < trigger_end_ns_.load())
      return true;
    std::lock_guard<std::mutex> lock(w->mutex);
    const int64_t tail = w->target - 1 - w->last_k;  // triggered, never arrived
    if (tail > 0) {
      w->gap_dropped += tail;
      if (recorder_) recorder_->CountDropped(w->index, tail);
    }
    w->last_k = w->target - 1;
    return false;
  }

  /// A camera that stopped (ended or failed): logged, marked in the recorder, the first such
  /// camera remembered; the whole take stops when options.stop_on_camera_loss.
  void MarkStopped(Worker* w, GrabStatus status, const std::string& error) {
    spdlog::error("{}: stopped: {}", w->source->name(),
                  error.empty() ? GrabStatusName(status) : error);
    {
      std::lock_guard<std::mutex> lock(w->mutex);
      w->stopped = true;
      w->error = error.empty() ? std::string(GrabStatusName(status)) : error;
    }
    if (recorder_) recorder_->MarkStopped(w->index);
    int expected = -1;
    lost_camera_.compare_exchange_strong(expected, w->index);
    if (options_.stop_on_camera_loss) stop_all_ = true;
  }

  /// Pops every complete frame set; every preview_every-th is written as the preview mosaic
  /// (outside the synchronizer's lock).
  void PopFrameSets(int64_t* sets_seen) {
    FrameSet set;
    std::unique_lock<std::mutex> sync_lock(sync_mutex_);
    while (sync_.Pop(&set)) {
      ++*sets_seen;
      if (options_.preview_every > 0 && *sets_seen % options_.preview_every == 0) {
        FrameSet copy = set;
        sync_lock.unlock();
        WritePreview(copy, sources_, options_.preview_tile_width, options_.preview_path);
        sync_lock.lock();
      }
    }
  }

  /// Every camera's live status; frame rates over the last `interval_s` seconds.
  std::vector<CaptureCameraStatus> CollectStatus(double interval_s) {
    std::vector<CaptureCameraStatus> status(n_);
    std::vector<RecorderCameraStats> rec;
    if (recorder_) rec = recorder_->stats();
    std::lock_guard<std::mutex> sync_lock(sync_mutex_);
    for (int c = 0; c < n_; ++c) {
      Worker& w = *workers_[c];
      std::lock_guard<std::mutex> lock(w.mutex);
      CaptureCameraStatus& s = status[c];
      s.name = w.source->name();
      s.fps = interval_s > 0 ? w.interval_delivered / interval_s : 0;
      w.interval_delivered = 0;
      s.delivered = w.delivered;
      s.written = recorder_ ? rec[c].written : 0;
      s.dropped = recorder_ ? rec[c].dropped() : w.gap_dropped;
      s.queue_depth = recorder_ ? rec[c].queue_depth : 0;
      s.offset_ns = sync_.stats().cameras[c].offset_ns;
      s.stopped = w.stopped;
      s.error = w.error;
    }
    return status;
  }

  /// One camera's summary from its worker and its recorder statistics (`rec`: nullptr when
  /// nothing was recorded).
  static CaptureCameraSummary SummarizeCamera(const Worker& w, const RecorderCameraStats* rec) {
    CaptureCameraSummary s;
    s.name = w.source->name();
    s.span = w.last_k + 1;
    s.delivered = w.delivered;
    s.written = rec ? rec->written : 0;
    s.dropped = rec ? rec->dropped() : w.gap_dropped;
    s.dropped_source = rec ? rec->dropped_source : w.gap_dropped;
    s.dropped_queue = rec ? rec->dropped_queue : 0;
    s.dropped_writer = rec ? rec->dropped_writer : 0;
    const SourceStats source_stats = w.source->stats();
    s.source_incomplete = source_stats.incomplete;
    s.source_underruns = source_stats.underruns;
    s.resend_requests = source_stats.resend_requests;
    s.resent_packets = source_stats.resent_packets;
    s.first_timestamp_ns = w.first_ts;
    s.last_timestamp_ns = w.last_ts;
    const double host_span_ns = static_cast<double>(w.last_host_ns - w.first_host_ns);
    s.achieved_fps = w.delivered > 1 && w.last_host_ns > w.first_host_ns
                         ? (w.delivered - 1) * 1e9 / host_span_ns
                         : 0;
    s.sent_fps =
        s.span > 1 && w.last_host_ns > w.first_host_ns ? (s.span - 1) * 1e9 / host_span_ns : 0;
    s.stopped = w.stopped;
    s.error = w.error;
    return s;
  }

  /// Why the run ended: "interrupted", a lost camera, or "frames reached".
  CaptureTermination Termination() const {
    if (interrupted_) return CaptureTermination::kInterrupted;
    if (lost_camera_.load() >= 0)
      return options_.stop_on_camera_loss ? CaptureTermination::kCameraLostTakeEnded
                                          : CaptureTermination::kCameraLost;
    return CaptureTermination::kFramesReached;
  }

  const std::vector<FrameSource*>& sources_;
  Recorder* recorder_;
  const CaptureOptions& options_;
  const int n_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::atomic<bool> stop_all_{false};
  bool interrupted_ = false;  // the caller's interrupt ended the take
  std::mutex sync_mutex_;     // guards sync_
  Synchronizer sync_;
  // Software trigger: the last trigger's time plus grace, after which missing frames are drops.
  SoftwareTriggerClock trigger_clock_;
  std::atomic<int64_t> trigger_end_ns_{INT64_MAX};  // set when the last trigger was fired
  std::atomic<int> lost_camera_{-1};
};

}  // namespace

CaptureSummary RunCapture(
    const std::vector<FrameSource*>& sources, Recorder* recorder, const CaptureOptions& options,
    const std::function<void(const std::vector<CaptureCameraStatus>&)>& on_status,
    const std::atomic<bool>* interrupt) {
  options.Check();
  if (sources.empty()) throw std::invalid_argument("RunCapture: no sources");
  CaptureSummary summary;
  const auto wall_start = SteadyClock::now();
  const double cpu_start = CpuSeconds();
  CaptureRun run(sources, recorder, options);  // frame targets from the sources' rates before Start
  if (!StartSources(sources, recorder, &summary)) return summary;
  run.StartWorkers();
  run.Supervise(on_status, interrupt);
  run.Finish(&summary);
  summary.wall_s = Seconds(wall_start);
  summary.cpu_s = CpuSeconds() - cpu_start;
  return summary;
}

}  // namespace mvcap
