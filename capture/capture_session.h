#pragma once
/// The capture loop: grabs from N sources on one thread each, records every frame of every
/// camera (Recorder), groups framesets for skew (Synchronizer), reports once a second, and ends
/// after a frame count or a duration, or when a camera stops (an option).
///
/// Frame accounting per camera: the take of camera c covers frame indices 0..N-1 counted from
/// its first delivered frame (Frame::trigger_index - first); each index is either written or
/// counted as dropped (frame-id gaps, incomplete buffers, full queue), so frames + dropped = N
/// for a camera that ran to the end and = its last index + 1 for one that stopped.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/synchronizer.h"
#include "capture/trigger_mode.h"

namespace mvcap {

class Recorder;

struct CaptureOptions {
  /// Frames to record per camera (its frame-index span); 0 uses `seconds` x the camera's fps.
  /// A camera slower than its nominal rate takes longer to reach it: the take always holds the
  /// same span for every camera that did not stop.
  int64_t frames = 0;
  double seconds = 0;  ///< duration at the nominal rate, s; used when frames == 0
  TriggerMode trigger = TriggerMode::kFree;
  /// kSoftware: triggers per second fired on all cameras together.
  double trigger_rate_hz = 25;
  /// A camera that stops (kFailed) ends the take for all (true) or the others go on (false).
  bool stop_on_camera_loss = false;
  int grab_timeout_ms = 200;  ///< per Grab() call, ms
  /// Software trigger: after the last trigger, how long to wait for the last frames before the
  /// missing ones are counted dropped, ms.
  int end_grace_ms = 2000;
  int status_interval_ms = 1000;  ///< on_status period, ms
  SynchronizerOptions sync;
  /// Every `preview_every` framesets write a mosaic of all views to preview_path (0 = never).
  int preview_every = 0;
  std::string preview_path;
  int preview_tile_width = 320;  ///< pixels per view in the mosaic

  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// What on_status gets once a second, per camera.
struct CaptureCameraStatus {
  std::string name;
  double fps = 0;         ///< frames delivered per second over the last interval
  int64_t delivered = 0;  ///< frames delivered since start
  int64_t written = 0;    ///< frames on disk (0 without a recorder)
  int64_t dropped = 0;    ///< frames counted as dropped (source gaps + recorder)
  int queue_depth = 0;    ///< frames waiting for the encoder
  int64_t offset_ns = 0;  ///< this camera's offset from the frameset time
  bool stopped = false;
  std::string error;  ///< why the camera stopped
};

struct CaptureCameraSummary {
  std::string name;
  int64_t span = 0;               ///< frame indices covered (first to last seen, or N)
  int64_t delivered = 0;          ///< frames Grab() returned inside the span
  int64_t written = 0;            ///< frames on disk
  int64_t dropped = 0;            ///< counted as dropped (take.json `dropped`) = the three below
  int64_t dropped_source = 0;     ///< never reached us: frame-id gaps, incomplete buffers
  int64_t dropped_queue = 0;      ///< refused by the recorder's full queue (encoder behind)
  int64_t dropped_writer = 0;     ///< lost to a failed writer
  int64_t source_incomplete = 0;  ///< of those: buffers with missing packets after resends
  int64_t source_underruns = 0;   ///< frames the driver had no free buffer for
  int64_t resend_requests = 0;    ///< GigE Vision packet resend requests sent
  int64_t resent_packets = 0;     ///< packets the camera resent
  int64_t first_timestamp_ns = 0, last_timestamp_ns = 0;
  /// Frames delivered per second: (delivered - 1) / host time between first and last delivery.
  double achieved_fps = 0;
  /// Frame ids the camera sent per second over the same time ((span - 1) / time).
  double sent_fps = 0;
  bool stopped = false;
  std::string error;
};

/// How RunCapture ended.
enum class CaptureTermination {
  kNotRun,               ///< RunCapture has not run
  kStartFailed,          ///< a source failed to prepare or start (see CaptureSummary::error)
  kFramesReached,        ///< every camera reached its last frame
  kInterrupted,          ///< the caller's interrupt flag ended the take
  kCameraLostTakeEnded,  ///< a camera stopped and, with stop_on_camera_loss, ended the take
  kCameraLost,           ///< a camera stopped; the others recorded to the end
};

/// A short stable name: "not run", "start failed", "frames reached", "interrupted",
/// "camera lost (take ended)", "camera lost (others recorded to the end)".
const char* TerminationName(CaptureTermination termination);

struct CaptureSummary {
  CaptureTermination termination = CaptureTermination::kNotRun;
  bool ok = false;  ///< every camera ran to the end and the recorder closed
  double wall_s = 0;
  double cpu_s = 0;  ///< this process's user + system CPU time during the run
  std::vector<CaptureCameraSummary> cameras;
  SyncStats sync;
  std::string error;  ///< first error, "" if none
  /// Multi-line report: termination, CPU, per camera span/written/dropped/fps.
  std::string BriefReport() const;
};

/// Starts all sources, records until done, stops them, closes the recorder (nullptr: no
/// recording) and returns the summary. `on_status` (may be empty) is called from the calling
/// thread every status_interval_ms; `interrupt` (may be nullptr) set to true ends the take
/// cleanly. Never throws on camera failures: they are in the summary.
CaptureSummary RunCapture(
    const std::vector<FrameSource*>& sources, Recorder* recorder, const CaptureOptions& options,
    const std::function<void(const std::vector<CaptureCameraStatus>&)>& on_status,
    const std::atomic<bool>* interrupt);

}  // namespace mvcap
