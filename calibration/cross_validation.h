#pragma once
/// Cross-validating a rig calibration: the take's frames split into two halves in time, each
/// calibrated alone, and per camera the halves' difference in units of their reported standard
/// deviations. Where the halves disagree beyond what their std allow (a chi-square test), the
/// linearized covariance is too optimistic for that camera (the model does not explain its views
/// as well as the residual noise says, or the cost valley is flat and curved), and the full
/// run's figures for it are scaled up by the observed ratio.

#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/rig.h"
#include "calibration/rig_calibrator.h"

namespace mvcap {

struct CrossValidationOptions {
  /// The chi-square tail probability below which a camera's halves count as inconsistent (its
  /// sum of squared normalised differences exceeds the chi-square quantile 1 - this, with one
  /// degree of freedom per compared quantity).
  double inconsistency_p = 0.01;
  /// Scale an inconsistent camera's reported standard deviations by its ratio (below).
  bool inflate = true;
  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
};

/// One camera's halves against each other: z = |a - b| / sqrt(std_a^2 + std_b^2) for fx, fy, cx,
/// cy (unless its intrinsics were held fixed), its rotation and centre relative to the gauge
/// camera (unless it is the gauge; those std are RMS norms, so E[z^2] = 1 there too).
struct CameraCrossValidation {
  std::string name;
  std::vector<std::string> quantities;  ///< "fx", "fy", "cx", "cy", "rotation", "centre"
  std::vector<double> z;                ///< same order
  double first_fx = 0, second_fx = 0;   ///< the halves' focal lengths, px
  /// sqrt(mean z^2): about 1 when the reported std describe the halves' spread.
  double ratio = 0;
  /// sum z^2 is within the chi-square quantile (1 - inconsistency_p, quantities.size() dof).
  bool consistent = true;
  /// Factor the full run's standard deviations were multiplied by (ratio when inconsistent and
  /// options.inflate, else 1).
  double scale = 1;
};

/// How the take's frames are split into the two halves.
enum class CrossValidationSplit {
  kHalvesInTime,  ///< before and from MiddleSharedFrame: independent stretches of the take
  /// Alternate runs of CrossValidationSummary::block_frames frames with a board view (1: every
  /// other such frame), the longest runs that give two halves that can be calibrated alone
  /// (when a half in time cannot be: a camera saw the board only in one stretch).
  kAlternateFrames,
};

struct CrossValidationSummary {
  bool computed = false;
  std::string message = "not run";  ///< why not, when !computed
  CrossValidationSplit split = CrossValidationSplit::kHalvesInTime;
  int split_frame = 0;  ///< kHalvesInTime: the second half starts here
  /// kAlternateFrames: why the halves in time could not be used, and the length of the runs.
  std::string halves_in_time_message;
  int block_frames = 0;
  std::vector<CameraCrossValidation> cameras;  ///< in the full rig's order
  /// One line per camera: its ratio, the worst quantity and whether its figures were scaled.
  std::string BriefReport() const;
};

/// The frame splitting `detections` into halves with as many framesets seen by two or more
/// cameras before as from it (the board may reach some cameras only late in the take).
int64_t MiddleSharedFrame(const TakeDetections& detections);

/// `detections` with every frame outside [first, last) marked "not processed".
TakeDetections DetectionsInFrames(const TakeDetections& detections, int64_t first, int64_t last);

/// `detections` with its frames that hold an accepted view taken in runs of `block` of them:
/// parity 0 keeps the first, third, ... run, parity 1 the second, fourth, ...; the other frames
/// marked "not processed". Throws std::invalid_argument when block < 1.
TakeDetections DetectionsOfAlternateBlocks(const TakeDetections& detections, int block, int parity);

/// DetectionsOfAlternateBlocks with runs of one frame: every other frame with a view.
TakeDetections DetectionsOfAlternateFrames(const TakeDetections& detections, int parity);

/// The run lengths CrossValidateRig tries, longest first: a quarter of the frames with an
/// accepted view, halved while above 1, then 1 (e.g. 14, 7, 3, 1 for 57 such frames).
std::vector<int> AlternateBlockSizes(const TakeDetections& detections);

/// Calibrates each half of `detections` (split at MiddleSharedFrame; when a half cannot be
/// calibrated alone, alternate runs of frames instead, the longest of AlternateBlockSizes that
/// work) with `options` (world frame: the
/// first camera; starting from `full_rig`'s intrinsics and poses, the full run's result) and
/// compares the halves camera by camera. When a camera is inconsistent and options.inflate, the
/// figures of `full`'s uncertainty for it (std, projection map, covariance) are scaled by its
/// ratio and its warnings redrawn (with options.uncertainty), and a warning says so. Returns
/// false with *cv's message when neither split gives two halves that can be calibrated (too few
/// views of a camera in one); `full` is then unchanged.
bool CrossValidateRig(const Board& board, const TakeDetections& detections,
                      const RigCalibrationOptions& options, const Rig& full_rig,
                      const CrossValidationOptions& cv_options, RigCalibrationSummary* full,
                      CrossValidationSummary* cv);

}  // namespace mvcap
