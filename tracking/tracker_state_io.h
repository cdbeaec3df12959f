#pragma once
/// A tracker's state after one frame as a JSON file, so that a later run (the next chunk of a
/// take) continues the track where this one was:
///
///     { "frame": 19, "params": [...], "previous_params": [...] | null,
///       "iou_history": [[...], ...] }
///
/// Doubles are written to round-trip exactly (17 significant digits).

#include <string>

#include "tracking/pose_tracker.h"

namespace mvcap {

/// Writes `state`, the state after frame `frame`, to `path`. False with one line naming the file
/// when it cannot be written.
bool WriteTrackerState(const std::string& path, int frame, const TrackerState& state, std::string* error);

/// Reads a file of WriteTrackerState. False with one line naming the file on a missing file, bad
/// JSON or a missing or non-numeric field.
bool ReadTrackerState(const std::string& path, int* frame, TrackerState* state, std::string* error);

}  // namespace mvcap
