#pragma once
/// The capture-time files of a take (docs/conventions.md, "Take folder"): mvcap's per-camera
/// `timestamps/<camera>.csv` and caliscope's one `timestamps.csv` for all cameras.

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "capture/take.h"

namespace mvcap {

/// Reads `frame,timestamp_ns` rows (header first, frames 0, 1, 2, ... in order) from `in`
/// into `out` (ns, one per row). `path` and `camera` only name the source in messages. Returns
/// false with one line naming the file and the line on a missing header, a malformed row, a
/// frame number out of order or a negative timestamp.
bool ReadTimestampsCsv(std::istream& in, const std::string& path, const std::string& camera,
                       std::vector<int64_t>* out, std::string* error);

/// As above from a file; a missing file is an error naming the camera.
bool ReadTimestampsCsv(const std::string& path, const std::string& camera,
                       std::vector<int64_t>* out, std::string* error);

/// caliscope's timestamps.csv, in one of two layouts told apart by the header:
/// "sync_index,cam_id,frame_index,frame_time" or the older "sync_index,cam_id,frame_time"
/// (times in seconds; columns found by name, so their order does not matter). Video frame k of
/// cam_<id> is that camera's k-th row in sync_index order. Fills timestamps_ns of the cameras
/// named cam_<id> (as many as each camera's `frames`) and *layout with the header read
/// ("caliscope sync_index,..."). Returns true without change (found = false) when the header is
/// another one; false with one line naming the file (and line) on a malformed row, a
/// non-finite or negative time, a negative cam_id, or fewer rows than a camera's video has
/// frames.
bool ReadCaliscopeTimestamps(std::istream& in, const std::string& path,
                             std::vector<TakeCamera>* cameras, bool* found, std::string* layout,
                             std::string* error);

/// As above from a file; no file is not an error (found = false).
bool ReadCaliscopeTimestamps(const std::string& path, std::vector<TakeCamera>* cameras, bool* found,
                             std::string* layout, std::string* error);

}  // namespace mvcap
