#pragma once
/// A rig: the cameras of the studio, and its file `rig.yaml` (docs/conventions.md).

#include <string>
#include <vector>

#include "calibration/camera.h"

namespace mvcap {

struct Rig {
  std::vector<Camera> cameras;

  /// Index of the camera with this name, or -1.
  int Find(const std::string& name) const;
};

/// Reads rig.yaml (OpenCV FileStorage YAML, top-level `cameras` sequence). Returns false and a
/// one-line message naming the file and the camera on any missing key or malformed matrix.
bool ReadRig(const std::string& path, Rig* rig, std::string* error);

/// Writes rig.yaml through a temporary file renamed into place, so a failure never leaves a
/// half-written file or replaces an existing one. Returns false with a message on I/O failure.
bool WriteRig(const std::string& path, const Rig& rig, std::string* error);

}  // namespace mvcap
