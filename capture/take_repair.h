#pragma once
/// Makes a take cut by a crash (kill -9, power loss, full disk) consistent again.

#include <string>

#include "capture/take.h"

namespace mvcap {

struct RepairSummary {
  int cameras_changed = 0;  ///< cameras whose take.json entry, CSV or video was rewritten
  /// Per camera: frames kept (min of complete video packets and timestamp rows).
  std::vector<int64_t> frames;
  std::string BriefReport() const;
};

/// After a crash the videos and timestamps/*.csv may hold up to a few frames more than the last
/// take.json snapshot (they are flushed per frame, take.json once a second). RepairTake counts
/// the complete frames of each video (demux, no decode) and the timestamp rows, keeps
/// min(video, rows) frames per camera (a truncated last frame is dropped; nothing counted as
/// written is lost), trims the video and CSV to it, and rewrites take.json with WriteTakeMetadata
/// (frame_count = max over cameras of frames + dropped; cameras that end earlier are `stopped`;
/// cameras with no complete frame are left out).
/// A consistent take is left as it is. Returns false with one line naming the file on failure.
bool RepairTake(const std::string& dir, RepairSummary* summary, std::string* error);

}  // namespace mvcap
