#pragma once
/// Known intrinsics as a Gaussian prior in the rig's bundle adjustment, and the calibration of
/// intrinsics from a dedicated take (the board close to each camera in turn) that provides them.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/camera.h"
#include "calibration/uncertainty.h"

namespace ceres {
class CostFunction;
}

namespace mvcap {

/// One camera's intrinsics with their covariance.
struct IntrinsicsPrior {
  Camera camera;  ///< name, image size, K and dist (the pose is ignored)
  /// Covariance of [fx fy cx cy dist...] (4 + dist.size() square), px and unitless.
  Eigen::MatrixXd covariance;
  /// The per-coordinate residual sigma (px) the covariance was scaled with. The prior enters the
  /// rig's bundle adjustment as residuals of that sigma, so that after the rig's covariance is
  /// scaled by its own sigma^2 the prior counts with its own covariance (exactly when the two
  /// sigmas agree).
  double sigma_px = 1.0;
  std::string source;  ///< where it came from, for the report ("intrinsics take DIR")
};

/// A ceres cost of two parameter blocks, intr (4: fx fy cx cy) and dist (max(num_dist, 1)):
/// the whitened difference sigma_px W (x - mean), W^T W the pseudo-inverse of the prior's
/// covariance (directions with a variance below 1e-12 of the largest are left free). Throws
/// std::invalid_argument when the covariance is not (4 + num_dist) square.
ceres::CostFunction* MakeIntrinsicsPriorCost(const IntrinsicsPrior& prior, int num_dist);

struct IntrinsicsTakeSummary {
  std::string camera;
  double rms_px = 0;
  int frames_used = 0;
  double coverage = 0;
  CameraUncertainty uncertainty;  ///< of that camera alone, in its own frame
};

/// Calibrates the intrinsics of every camera of `detections` that sees the board in at least
/// `min_frames` views, each camera alone (a one-camera bundle adjustment with `options`; its
/// pose is irrelevant), with the covariance of the result. Cameras with fewer views are skipped
/// and named in *skipped. Returns false with one line naming the camera when a solve fails.
bool CalibrateIntrinsicsTake(const Board& board, const TakeDetections& detections,
                             const struct RigCalibrationOptions& options, int min_frames,
                             const std::string& source, std::vector<IntrinsicsPrior>* priors,
                             std::vector<IntrinsicsTakeSummary>* summaries,
                             std::vector<std::string>* skipped, std::string* error);

}  // namespace mvcap
