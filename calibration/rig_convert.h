#pragma once
/// Reading and writing rigs in other tools' formats. Every conversion from another
/// convention (Qualisys sensor units and millimetres, Rodrigues vectors, world-from-camera poses)
/// happens here and nowhere else (docs/conventions.md).

#include <optional>
#include <string>

#include "calibration/rig.h"

namespace mvcap {

enum class RigFormat {
  kMvcapYaml,        ///< rig.yaml (docs/conventions.md)
  kEasyMocap,        ///< EasyMocap / OpenCV intri.yml + extri.yml in one folder
  kCameraArrayToml,  ///< anipose / caliscope camera_array.toml (also Pose2Sim's Calib.toml)
  kQualisysQca,      ///< Qualisys .qca.txt (read only)
};

/// Parses "mvcap", "easymocap", "toml", "qualisys"; nullopt otherwise.
std::optional<RigFormat> ParseRigFormat(const std::string& name);
/// Guesses the format from a path: *.toml, *.qca / *.qca.txt, intri.yml / extri.yml or a folder
/// holding intri.yml: EasyMocap; any other *.yaml / *.yml: mvcap. nullopt when unknown.
std::optional<RigFormat> GuessRigFormat(const std::string& path);

struct RigConvertOptions {
  /// Image size for formats that may not store it (EasyMocap without H_/W_ keys), pixels; 0 = the
  /// file must store it.
  int image_width = 0;
  int image_height = 0;
};

/// Reads a rig in `format`. EasyMocap: `path` is the folder or either of intri.yml / extri.yml
/// (the other is read from the same folder): K_<name>, dist_<name>, Rot_<name> (3x3) or
/// R_<name> (Rodrigues 3x1), T_<name> (m), optional H_<name> / W_<name>. TOML: one table per
/// camera with size [w, h], matrix (3x3), distortions (4, 5 or 8), rotation (Rodrigues 3-vector
/// as anipose, or a 3x3 matrix as caliscope), translation (m), all cam_from_world; the table's
/// `name` or its key names the camera; non-camera tables (metadata) are skipped. Qualisys: camera
/// `serial` names it; intrinsics in sensor units (64 x pixels) relative to the sensor origin,
/// principal point shifted by the video field of view's left/top, image size from fov_video;
/// distortion radialDistortion1..3, tangentalDistortion1..2 taken as OpenCV k1 k2 k3 p1 p2
/// (unitless); transform = camera orientation r11..r33 and position x, y, z in mm, in a camera
/// frame with y up and z backwards (the OpenCV frame turned 180 degrees about x), as Pose2Sim reads
/// it. Returns false with one line naming the file and camera on any failure, including the
/// values CheckRigValues refuses (NaN, a non-rotation, duplicate names).
bool ReadRigAs(const std::string& path, RigFormat format, const RigConvertOptions& options,
               Rig* rig, std::string* error);

/// Writes a rig in `format` (temporary files renamed into place). EasyMocap: `path` is the
/// output folder (intri.yml and extri.yml with names, K_, dist_, R_, Rot_, T_, H_, W_). TOML: the
/// anipose layout ([cam_name] name, size, matrix, distortions, rotation as a Rodrigues vector,
/// translation in m). Qualisys cannot be written (returns false).
bool WriteRigAs(const std::string& path, RigFormat format, const Rig& rig, std::string* error);

}  // namespace mvcap
