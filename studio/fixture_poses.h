#pragma once
/// The ground-truth poses of a fixture take (performance_gt/poses.json, written by
/// WriteFixtures): per frame, the root translation and the local joint rotations of the
/// fixture's template skeleton (bodies/template.json).

#include <string>
#include <vector>

#include "deform/skeleton.h"

namespace mvcap {

/// One frame of poses.json.
struct FixturePose {
  int frame = 0;  ///< take frame index
  Pose pose;      ///< root translation (m, world frame) and local rotations, one per joint
};

/// Reads poses.json at `path`: {"frames": [{"frame": N, "root_translation": [x, y, z],
/// "local_rotations_wxyz": [[w, x, y, z], ...]}, ...]}, in file order. Returns false with
/// "<path>: <reason>" in `error` when the file is missing or malformed (a missing key, a
/// non-numeric value, a rotation without four components). The rotations are used as written
/// (WriteFixtures writes unit quaternions).
bool ReadFixturePoses(const std::string& path, std::vector<FixturePose>* poses, std::string* error);

}  // namespace mvcap
