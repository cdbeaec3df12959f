#pragma once
/// Groups the frames of N cameras into framesets (one frame per camera taken at the same
/// moment), by timestamp within a tolerance or by trigger index, and counts per camera what was
/// dropped (missing from a frameset), duplicated (two frames for one frameset) and how far its
/// clock drifts from the others.

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame.h"

namespace mvcap {

struct SynchronizerOptions {
  enum class Mode {
    kTimestamp,  ///< frames within tolerance_ns of a frameset's reference time belong to it
    kTrigger,    ///< frames with the same Frame::trigger_index belong together
  };
  Mode mode = Mode::kTimestamp;
  /// kTimestamp: largest |timestamp - frameset time| for a frame to join it, ns. Half a frame
  /// period is the natural choice (20 ms at 25 fps).
  int64_t tolerance_ns = 20000000;
  /// A frameset is emitted incomplete once a frame newer than its time by more than this
  /// arrived from any camera (cameras that stalled do not hold the others back), ns.
  int64_t max_latency_ns = 1000000000;
  /// kTrigger: emit a frameset incomplete once any camera is this many triggers ahead.
  int64_t max_trigger_lag = 25;

  /// Throws std::invalid_argument naming the field when out of range.
  void Check() const;
};

/// One moment seen by all cameras. frames[c] is valid when present[c].
struct FrameSet {
  int64_t index = 0;           ///< 0, 1, 2, ... in emission order
  int64_t timestamp_ns = 0;    ///< reference time: mean of the present frames' timestamps
  int64_t trigger_index = -1;  ///< kTrigger: the trigger; -1 in kTimestamp mode
  std::vector<Frame> frames;
  std::vector<bool> present;
  /// max - min timestamp over the present frames, ns (0 with fewer than two).
  int64_t skew_ns = 0;
  bool complete() const;
};

struct SyncCameraStats {
  int64_t frames = 0;      ///< frames pushed
  int64_t matched = 0;     ///< frames placed in an emitted frameset
  int64_t dropped = 0;     ///< emitted framesets this camera is missing from
  int64_t duplicated = 0;  ///< frames discarded because the camera already had one in the set
  int64_t late = 0;        ///< frames older than the last emitted frameset (discarded)
  /// Offset of this camera's timestamps from the frameset time: latest and first, ns.
  int64_t offset_ns = 0;
  int64_t first_offset_ns = 0;
  int64_t max_abs_offset_ns = 0;
  /// Drift: change of the offset since the first frameset, ns (offset_ns - first_offset_ns),
  /// and its rate in ns per second of take time (least-squares slope).
  int64_t drift_ns = 0;
  double drift_ns_per_s = 0;
};

struct SyncStats {
  int64_t framesets = 0;
  int64_t complete_framesets = 0;
  int64_t max_skew_ns = 0;
  double mean_skew_ns = 0;  ///< over emitted framesets with two or more frames
  std::vector<SyncCameraStats> cameras;
  /// Multi-line summary: framesets, skew, per camera dropped/duplicated/drift.
  std::string BriefReport() const;
};

/// Not thread-safe: one thread pushes and pops (wrap it in a mutex for several producers).
class Synchronizer {
 public:
  /// `num_cameras` >= 1 (else std::invalid_argument).
  Synchronizer(int num_cameras, const SynchronizerOptions& options);
  ~Synchronizer();

  /// Adds a frame of `camera`. Frames of one camera must come in timestamp (or trigger) order;
  /// one that belongs to an already emitted frameset is counted `duplicated` if the camera was in
  /// it, else `late`, and discarded.
  void Push(int camera, const Frame& frame);
  /// Moves the oldest finished frameset into `out`; false when none is finished yet.
  bool Pop(FrameSet* out);
  /// Finishes every open frameset (end of stream); Pop() then returns them.
  void Flush();
  const SyncStats& stats() const { return stats_; }
  int num_cameras() const { return num_cameras_; }

 private:
  struct Pending;
  void EmitReady(bool flush);
  void Emit(Pending* pending);
  int num_cameras_;
  SynchronizerOptions options_;
  std::deque<Pending> open_;
  std::deque<FrameSet> ready_;
  std::vector<int64_t> newest_ns_;        // newest timestamp (or trigger) per camera
  int64_t last_emitted_key_ = INT64_MIN;  // reference time / trigger of the last emitted set
  std::vector<bool> last_emitted_present_;
  int64_t first_set_time_ns_ = INT64_MIN;
  // Least-squares sums per camera for the drift slope (x = set time in s, y = offset in ns).
  struct Fit {
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  };
  std::vector<Fit> fits_;
  double skew_sum_ns_ = 0;
  int64_t skew_count_ = 0;
  SyncStats stats_;
};

}  // namespace mvcap
