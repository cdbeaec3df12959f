#include "console/live_session.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "capture/source_spec.h"

namespace mvcap {
namespace fs = std::filesystem;

namespace {

bool ValidTakeName(const std::string& name) {
  if (name.empty() || name[0] == '.' || name.size() > 100) return false;
  for (char c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.')
      return false;
  return true;
}

nlohmann::json TakeJson(const std::string& name, const std::string& dir, const CaptureSummary& s) {
  nlohmann::json cams = nlohmann::json::array();
  for (const CaptureCameraSummary& c : s.cameras)
    cams.push_back({{"name", c.name},
                    {"written", c.written},
                    {"dropped", c.dropped},
                    {"dropped_source", c.dropped_source},
                    {"dropped_queue", c.dropped_queue},
                    {"dropped_writer", c.dropped_writer},
                    {"achieved_fps", c.achieved_fps}});
  return {{"name", name},     {"dir", dir},
          {"ok", s.ok},       {"termination", TerminationName(s.termination)},
          {"error", s.error}, {"wall_s", s.wall_s},
          {"cameras", cams}};
}

}  // namespace

void LiveSessionOptions::Check() const {
  if (camera_specs.empty()) throw std::invalid_argument("LiveSessionOptions: no camera_specs");
  if (record_dir.empty()) throw std::invalid_argument("LiveSessionOptions: empty record_dir");
  if (status_interval_ms < 10)
    throw std::invalid_argument("LiveSessionOptions: status_interval_ms < 10");
  recorder.Check();
  if (queue_budget_bytes < 0)
    throw std::invalid_argument("LiveSessionOptions: queue_budget_bytes < 0");
  if (!(max_queue_seconds > 0))
    throw std::invalid_argument("LiveSessionOptions: max_queue_seconds <= 0");
}

int RecorderQueueCapacity(const std::vector<RecorderCamera>& cameras,
                          const LiveSessionOptions& options) {
  const int floor = options.recorder.queue_capacity;
  if (cameras.empty()) return floor;
  double capacity = 1e9;
  for (const RecorderCamera& c : cameras) {
    const double frame_bytes = double(c.width) * c.height * (c.pixel_format == "bgr8" ? 3 : 1);
    const double by_memory = double(options.queue_budget_bytes) / (cameras.size() * frame_bytes);
    capacity = std::min({capacity, by_memory, options.max_queue_seconds * c.fps});
  }
  return std::max(floor, static_cast<int>(capacity));
}

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6 + usage.ru_stime.tv_sec +
         usage.ru_stime.tv_usec * 1e-6;
}

std::unique_ptr<LiveSession> LiveSession::Open(const LiveSessionOptions& options,
                                               std::string* error) {
  options.Check();
  std::unique_ptr<LiveSession> session(new LiveSession());
  session->options_ = options;
  SourceSettings settings;
  settings.trigger = options.trigger;
  for (const std::string& spec : options.camera_specs) {
    std::vector<std::unique_ptr<FrameSource>> opened;
    if (!OpenSources(spec, settings, &opened, error)) return nullptr;
    const bool loop = spec.rfind("take:", 0) == 0;
    for (auto& s : opened)
      session->sources_.push_back(std::make_unique<LiveSource>(std::move(s), loop));
  }
  session->start_ns_ = MonotonicNowNs();
  session->thread_ = std::thread([s = session.get()] { s->Loop(); });
  return session;
}

LiveSession::~LiveSession() {
  quit_ = true;
  interrupt_ = true;
  if (thread_.joinable()) thread_.join();
}

void LiveSession::Loop() {
  while (!quit_) {
    RunOnce();
    if (!quit_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void LiveSession::RunOnce() {
  std::string name;
  double seconds = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    name.swap(pending_name_);
    seconds = pending_seconds_;
    interrupt_ = false;
    if (!name.empty()) {
      recording_ = true;
      recording_name_ = name;
      recording_seconds_ = seconds;
      recording_start_ns_ = MonotonicNowNs();
    }
  }
  std::vector<FrameSource*> raw;
  std::vector<RecorderCamera> cameras;
  for (const auto& s : sources_) {
    raw.push_back(s.get());
    cameras.push_back({s->name(), s->width(), s->height(),
                       s->fps() > 0 ? s->fps() : options_.trigger_rate_hz, s->pixel_format()});
  }
  CaptureOptions capture;
  capture.trigger = options_.trigger;
  capture.trigger_rate_hz = options_.trigger_rate_hz;
  capture.status_interval_ms = options_.status_interval_ms;
  capture.seconds = !name.empty() && seconds > 0 ? seconds : 365.0 * 24 * 3600;
  if (options_.trigger != TriggerMode::kFree)
    capture.sync.mode = SynchronizerOptions::Mode::kTrigger;
  std::unique_ptr<Recorder> recorder;
  const std::string dir = name.empty() ? "" : (fs::path(options_.record_dir) / name).string();
  if (!name.empty()) {
    RecorderOptions ro = options_.recorder;
    ro.queue_capacity = RecorderQueueCapacity(cameras, options_);
    ro.source = "import";
    ro.clock = sources_.empty() ? "device" : sources_[0]->clock();
    std::string error;
    recorder = Recorder::Open(dir, cameras, ro, &error);
    std::lock_guard<std::mutex> lock(mutex_);
    if (!recorder) {
      last_take_ = {{"name", name}, {"dir", dir}, {"ok", false}, {"error", error}};
      recording_ = false;
      name.clear();
    } else {
      recording_start_ns_ = MonotonicNowNs();
    }
  }
  auto on_status = [this](const std::vector<CaptureCameraStatus>& status) {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = status;
  };
  const CaptureSummary summary = RunCapture(raw, recorder.get(), capture, on_status, &interrupt_);
  if (recorder) {
    std::string error;
    recorder->Close(&error);
    spdlog::info("console: take {}: {}", dir, TerminationName(summary.termination));
    std::lock_guard<std::mutex> lock(mutex_);
    last_take_ = TakeJson(name, dir, summary);
    if (!error.empty()) last_take_["error"] = error;
    recording_ = false;
  }
}

bool LiveSession::StartRecording(const std::string& name, double seconds, std::string* error) {
  if (!ValidTakeName(name)) {
    if (error) *error = "take name '" + name + "': use letters, digits, '-', '_' and '.'";
    return false;
  }
  if (!(seconds >= 0)) {
    if (error) *error = "take " + name + ": seconds must be >= 0";
    return false;
  }
  const fs::path dir = fs::path(options_.record_dir) / name;
  std::lock_guard<std::mutex> lock(mutex_);
  if (recording_ || !pending_name_.empty()) {
    if (error) *error = "already recording " + (recording_ ? recording_name_ : pending_name_);
    return false;
  }
  if (fs::exists(dir)) {
    if (error) *error = dir.string() + ": already exists";
    return false;
  }
  pending_name_ = name;
  pending_seconds_ = seconds;
  interrupt_ = true;
  return true;
}

void LiveSession::StopRecording() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (recording_) interrupt_ = true;
}

Frame LiveSession::Latest(int camera) const { return sources_.at(camera)->Latest(); }

bool LiveSession::LatestJpeg(int camera, int width, int quality,
                             std::vector<unsigned char>* jpeg) const {
  if (camera < 0 || camera >= num_cameras()) return false;
  const cv::Mat image = DisplayImage(sources_[camera]->Latest(), width);
  if (image.empty()) return false;
  return cv::imencode(".jpg", image, *jpeg,
                      {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)});
}

nlohmann::json LiveSession::Status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json cams = nlohmann::json::array();
  double min_offset_ms = 0.0, max_offset_ms = 0.0;
  for (size_t c = 0; c < sources_.size(); ++c) {
    const LiveSource& s = *sources_[c];
    nlohmann::json j = {{"name", s.name()},
                        {"width", s.width()},
                        {"height", s.height()},
                        {"pixel_format", s.pixel_format()},
                        {"nominal_fps", s.fps()},
                        {"fps", 0.0},
                        {"delivered", 0},
                        {"written", 0},
                        {"dropped", 0},
                        {"queue_depth", 0},
                        {"offset_ms", 0.0},
                        {"stopped", false},
                        {"error", ""}};
    if (c < status_.size()) {
      const CaptureCameraStatus& st = status_[c];
      j.update({{"fps", st.fps},
                {"delivered", st.delivered},
                {"written", st.written},
                {"dropped", st.dropped},
                {"queue_depth", st.queue_depth},
                {"offset_ms", st.offset_ns / 1e6},
                {"stopped", st.stopped},
                {"error", st.error}});
      if (!st.stopped) {
        min_offset_ms = std::min(min_offset_ms, st.offset_ns / 1e6);
        max_offset_ms = std::max(max_offset_ms, st.offset_ns / 1e6);
      }
    }
    cams.push_back(j);
  }
  const double now_s = (MonotonicNowNs() - start_ns_) * 1e-9;
  nlohmann::json recording = {{"active", recording_ || !pending_name_.empty()}};
  if (recording_)
    recording.update({{"name", recording_name_},
                      {"dir", (fs::path(options_.record_dir) / recording_name_).string()},
                      {"seconds", recording_seconds_},
                      {"elapsed_s", (MonotonicNowNs() - recording_start_ns_) * 1e-9}});
  return {{"cameras", cams},
          {"trigger", TriggerModeName(options_.trigger)},
          {"skew_ms", max_offset_ms - min_offset_ms},
          {"recording", recording},
          {"last_take", last_take_},
          {"cpu_s", ProcessCpuSeconds()},
          {"wall_s", now_s}};
}

}  // namespace mvcap
