#pragma once
/// A rig: the cameras of the studio, and its file `rig.yaml` (docs/conventions.md).

#include <string>
#include <vector>

#include "calibration/camera.h"

namespace cv {
class FileNode;
}

namespace mvcap {

struct Rig {
  std::vector<Camera> cameras;

  /// Index of the camera with this name, or -1.
  int Find(const std::string& name) const;
};

/// Largest image side a rig camera may have (pixels); larger is a corrupt file.
constexpr int kMaxRigImageSide = 65536;

/// Checks the values of a rig as read from any file format: per camera finite K, dist,
/// rotation and translation, a rotation that is one (orthonormal within 1e-4, determinant +1),
/// an image size in 1..kMaxRigImageSide, and names that are unique and not empty. Returns false
/// with one line naming the camera and the field (no file name: the readers add it).
bool CheckRigValues(const Rig& rig, std::string* what);

/// Whether an OpenCV FileStorage node is an opencv-matrix whose integer `rows` x `cols` is at
/// most `max_elements`: checked before `node >> mat`, which allocates what the file declares.
bool MatFits(const cv::FileNode& node, int max_elements);

/// Reads rig.yaml (OpenCV FileStorage YAML, top-level `cameras` sequence). Returns false and a
/// one-line message naming the file and the camera on any missing key, malformed matrix or a
/// value CheckRigValues refuses; the rig then has no cameras.
bool ReadRig(const std::string& path, Rig* rig, std::string* error);

/// Writes rig.yaml through a temporary file renamed into place, so a failure never leaves a
/// half-written file or replaces an existing one. Returns false with a message on I/O failure.
bool WriteRig(const std::string& path, const Rig& rig, std::string* error);

}  // namespace mvcap
