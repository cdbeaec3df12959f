#pragma once
/// A tracker's state after one frame as a JSON file, so that a later run (the next chunk of a
/// take) continues the track where this one was:
///
///     { "frame": 19, "params": [...], "previous_params": [...] | null,
///       "iou_history": [[...], ...], "confidences": [...] }
///
/// Doubles are written to round-trip exactly (17 significant digits). "confidences" holds the
/// forward pass's confidence (the weakest fitted camera's IoU; null where no camera was fitted) of
/// every frame tracked before, from the take's first frame to "frame": the next chunk judges its
/// suspect frames against the median of the whole take so far, as one run over the take does.
/// A file without it (an older one) reads as no earlier frames.

#include <string>
#include <vector>

#include "tracking/pose_tracker.h"

namespace mvcap {

/// What a run continuing a track takes over from the run before it.
struct TrackContinuation {
  int frame = -1;      ///< the last frame tracked before the continuation starts
  TrackerState state;  ///< the tracker's state after `frame`
  /// Forward-pass confidences of the frames up to `frame`, oldest first (NaN: no camera fitted).
  std::vector<double> confidences;
};

/// Writes `continuation` to `path`. False with one line naming the file when it cannot be written.
bool WriteTrackerState(const std::string& path, const TrackContinuation& continuation,
                       std::string* error);

/// Reads a file of WriteTrackerState. False with one line naming the file on a missing file, bad
/// JSON or a missing or non-numeric field.
bool ReadTrackerState(const std::string& path, TrackContinuation* continuation, std::string* error);

}  // namespace mvcap
