#pragma once
/// Matching a rig to the videos of a take when a video was resampled after calibration: the
/// Pose2Sim cameras cam01/cam02 decode at 1080x1920 while their calibration (and its own
/// calibration photos) are 1088x1920, and registering the two shows the video is the calibrated
/// image scaled horizontally (a shift growing from 0 px at the left edge to 7 px at the right),
/// not cropped.

#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/take.h"

namespace mvcap {

/// Options of FitRigToTake.
struct RigVideoFitOptions {
  /// Largest relative size difference per axis taken as a resampling (larger ones are errors:
  /// a different camera or a crop, which scaling would hide).
  double max_relative_change = 0.02;
  /// Throws std::invalid_argument when max_relative_change is not in [0, 0.5].
  void Check() const;
};

/// For every rig camera the take has whose image size differs from the take's video size by at
/// most max_relative_change per axis: scales fx, cx by width_video / width_rig and fy, cy by
/// height_video / height_rig about the pixel-centre convention of docs/conventions.md
/// (c' = (c + 0.5) s - 0.5), and sets the new size; distortion (normalized coordinates) is kept.
/// `notes` (optional) gets one line per changed camera. Returns false, `rig` unchanged, with one
/// line naming the camera when a size differs by more. Cameras the take lacks are left alone.
bool FitRigToTake(const Take& take, const RigVideoFitOptions& options, Rig* rig,
                  std::vector<std::string>* notes, std::string* error);

}  // namespace mvcap
