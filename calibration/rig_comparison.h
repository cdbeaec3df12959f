#pragma once
/// Comparing a calibrated rig with a ground-truth rig (synthetic fixtures: the accuracy targets
/// against their truth).

#include <string>
#include <vector>

#include "calibration/rig.h"

namespace mvcap {

/// One camera's errors against the truth.
struct CameraComparison {
  std::string name;
  double focal_error_percent = 0;       ///< 100 |fx_est / fx_true - 1|
  double principal_point_error_px = 0;  ///< |(cx, cy)_est - (cx, cy)_true|
  double centre_error_mm = 0;           ///< after the similarity below
  double rotation_error_deg = 0;        ///< after the similarity's rotation
};

/// Errors of every camera of the truth and their maxima.
struct RigComparison {
  std::vector<CameraComparison> cameras;  ///< in the truth's camera order
  double scale_to_truth = 1;              ///< scale of the similarity (1 = metric scale right)
  double max_focal_error_percent = 0, max_principal_point_error_px = 0, max_centre_error_mm = 0,
         max_rotation_error_deg = 0;

  /// True when every maximum is within the given limits.
  bool Within(double focal_percent, double principal_point_px, double centre_mm,
              double rotation_deg) const;
  /// One line: the four maxima and the scale.
  std::string BriefReport() const;
};

/// Compares `estimate` with `truth` (cameras matched by name). Intrinsics compare directly; the
/// poses after the similarity (Umeyama, with scale) that best maps the estimated camera centres
/// onto the true ones, since the estimated world frame comes from a board, not the truth's origin.
/// Throws std::invalid_argument when `estimate` lacks a camera of `truth` or there are fewer than
/// 3 cameras (the similarity is not defined).
RigComparison CompareRigs(const Rig& truth, const Rig& estimate);

}  // namespace mvcap
