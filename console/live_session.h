#pragma once
/// The console's live rig: every camera grabbed by the capture session (capture/
/// capture_session.h) on its own threads, all the time; the page reads the newest frame of each
/// camera (LiveSource) and the session's once-a-second status, and asks for a take to be
/// recorded. Recording restarts the session with a Recorder (capture/recorder.h), so a recorded
/// take is exactly what `mvcap capture` would write.

#include <atomic>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "capture/capture_session.h"
#include "capture/recorder.h"
#include "console/live_source.h"

namespace mvcap {

struct LiveSessionOptions {
  /// Camera specs as `mvcap capture --camera` takes them (take:<dir> replays at the recorded
  /// pace and loops).
  std::vector<std::string> camera_specs;
  /// Folder under which recorded takes are created (one sub-folder per take name).
  std::string record_dir = ".";
  RecorderOptions recorder;
  /// Memory the recorder's queues may hold, all cameras together, bytes: each camera's
  /// queue_capacity is raised to its share of this (never above max_queue_seconds of frames,
  /// never below recorder.queue_capacity), so that a starved encoder catches up instead of
  /// dropping. 1 GiB is 10 s for 8 cameras of 480x360 BGR, 2 s (the floor) at 2 MP.
  int64_t queue_budget_bytes = int64_t{1} << 30;
  double max_queue_seconds = 10;  ///< upper bound of a camera's queue, seconds of frames
  TriggerMode trigger = TriggerMode::kFree;
  double trigger_rate_hz = 25;
  int status_interval_ms = 1000;  ///< how often the status is refreshed, ms
  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// Frames each camera's recorder queue holds for `cameras` (sizes, formats, fps) under
/// `options`' memory budget: min(budget / (cameras x frame bytes), max_queue_seconds x fps),
/// at least options.recorder.queue_capacity. The smallest over the cameras; frame bytes are
/// width x height x 3 for bgr8, x 1 otherwise.
int RecorderQueueCapacity(const std::vector<RecorderCamera>& cameras,
                          const LiveSessionOptions& options);

class LiveSession {
 public:
  /// Opens every camera and starts streaming (no recording). Returns nullptr with one line naming
  /// the camera on failure.
  static std::unique_ptr<LiveSession> Open(const LiveSessionOptions& options, std::string* error);
  /// Stops streaming; a take being recorded is closed first (its frames stay on disk).
  ~LiveSession();

  int num_cameras() const { return static_cast<int>(sources_.size()); }
  /// Camera `camera`'s newest frame as JPEG, scaled to `width` px wide (0: full size),
  /// `quality` 1..100. False before its first frame or for an index out of range.
  bool LatestJpeg(int camera, int width, int quality, std::vector<unsigned char>* jpeg) const;
  /// Camera `camera`'s newest frame (empty before the first; out of range throws).
  Frame Latest(int camera) const;

  /// Starts recording a take into record_dir/`name` for `seconds` (0: until StopRecording()).
  /// Returns false with a message for a bad name (letters, digits, '-', '_', '.', not starting
  /// with '.'), an existing folder, or while already recording.
  bool StartRecording(const std::string& name, double seconds, std::string* error);
  /// Ends the take being recorded (no-op when none).
  void StopRecording();

  /// {"cameras": [{name, width, height, pixel_format, nominal_fps, fps, delivered, written,
  /// dropped, queue_depth, offset_ms, stopped, error}], "skew_ms", "trigger", "recording": {active,
  /// name, dir, seconds, elapsed_s}, "last_take": {name, dir, ok, termination, error, cameras:
  /// [{name, written, dropped, achieved_fps}]}, "cpu_s", "wall_s"} (cpu_s: this process since
  /// start). offset_ms: the camera's timestamp minus its last frameset's mean timestamp (the
  /// replayed timestamps for a take:), ms; skew_ms: the spread of those offsets over the cameras
  /// still delivering (the last frameset's skew), ms.
  nlohmann::json Status() const;

 private:
  LiveSession() = default;
  void Loop();
  void RunOnce();

  LiveSessionOptions options_;
  std::vector<std::unique_ptr<LiveSource>> sources_;
  std::thread thread_;
  std::atomic<bool> quit_{false};
  std::atomic<bool> interrupt_{false};
  mutable std::mutex mutex_;
  std::vector<CaptureCameraStatus> status_;
  // Recording request and state, guarded by mutex_.
  std::string pending_name_;
  double pending_seconds_ = 0;
  bool recording_ = false;
  std::string recording_name_;
  double recording_seconds_ = 0;
  int64_t recording_start_ns_ = 0;
  nlohmann::json last_take_;
  int64_t start_ns_ = 0;
};

/// This process's user + system CPU time, s.
double ProcessCpuSeconds();

}  // namespace mvcap
