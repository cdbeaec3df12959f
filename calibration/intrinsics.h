#pragma once
/// Intrinsic calibration of one camera from board detections (OpenCV calibrateCamera).

#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/camera.h"

namespace mvcap {

struct IntrinsicsOptions {
  /// Distortion model: 0, 4, 5 (k1 k2 p1 p2 k3) or 8 (rational) coefficients.
  int num_dist = 5;
  /// Keep the principal point at the image centre ((w-1)/2, (h-1)/2).
  bool fix_principal_point = false;
  /// Keep fy / fx at 1 (CALIB_FIX_ASPECT_RATIO).
  bool fix_aspect_ratio = false;
  /// Tangential distortion p1 = p2 = 0.
  bool zero_tangential = false;
  /// Frame selection for coverage: at most this many views, chosen greedily to cover a 10 x 10
  /// grid of image cells (then by corner count). 0 = all views.
  int max_frames = 40;
  /// Fewer accepted views than this is an error.
  int min_frames = 3;
  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
  /// The cv::calibrateCamera flags these options mean.
  int OpenCvFlags() const;
};

/// How CalibrateIntrinsics ended.
enum class IntrinsicsTermination {
  kNotRun,                 ///< CalibrateIntrinsics was not called
  kCalibrated,             ///< K and dist set
  kTooFewViews,            ///< fewer usable views than options.min_frames
  kCalibrateCameraFailed,  ///< OpenCV threw in both the staged and the direct fit
  kDiverged,               ///< the RMS is not finite or the focal length not positive
};

struct IntrinsicsSummary {
  bool success = false;  ///< termination == kCalibrated
  IntrinsicsTermination termination = IntrinsicsTermination::kNotRun;
  std::string message = "CalibrateIntrinsics was not called.";  ///< the termination as a phrase
  double rms_px = 0;         ///< calibrateCamera's RMS reprojection error over the used views
  int frames_available = 0;  ///< accepted detections given
  int frames_used = 0;
  std::vector<int> frames;               ///< indices (into the views given) used
  std::vector<double> per_frame_rms_px;  ///< per used view
  double coverage = 0;  ///< fraction of the 10 x 10 image grid with a corner in a used view
  std::string BriefReport() const;
};

/// Calibrates `camera`'s K and dist from `views` (one detection per image; rejected ones are
/// skipped) of a width x height camera. camera->name is used in messages; its pose is left as is.
/// Returns false with one line naming the camera when there are too few usable views or OpenCV
/// fails. Throws std::invalid_argument on bad options or sizes.
bool CalibrateIntrinsics(const Board& board, const std::vector<BoardDetection>& views, int width,
                         int height, const IntrinsicsOptions& options, Camera* camera,
                         IntrinsicsSummary* summary, std::string* error);

/// Fraction of a grid x grid partition of the image that holds at least one detected corner of
/// the accepted views.
double ImageCoverage(const std::vector<BoardDetection>& views, int width, int height,
                     int grid = 10);

}  // namespace mvcap
