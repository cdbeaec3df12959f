#pragma once
/// Outputs of a rig calibration besides rig.yaml: report.json and pictures.

#include <opencv2/core/mat.hpp>
#include <string>

#include "calibration/board_detector.h"
#include "calibration/cross_validation.h"
#include "calibration/rig.h"
#include "calibration/rig_calibrator.h"

namespace mvcap {

/// Writes report.json (temporary file renamed into place):
/// {"rms_px", "cameras": [{name, rms_px, frames_used, frames_rejected, coverage, observations,
///  outliers, intrinsics_rms_px, fx, fy, cx, cy, centre_in_world}], "pairs": [{a, b,
///  co_observations, in_spanning_tree}], "bundle_adjustment": {termination, initial_cost,
///  final_cost, iterations, num_residuals, solve_time_s, ceres}, "brief_report"}.
/// Camera names appear in pairs as "a"/"b". Returns false with a message on I/O failure.
/// `cross_validation` (optional): its figures as "cross_validation": {computed, message,
/// split_frame, cameras: [{name, ratio, consistent, scale, z: {quantity: value}}]}.
bool WriteCalibrationReport(const std::string& path, const Rig& rig,
                            const RigCalibrationSummary& summary, std::string* error,
                            const CrossValidationSummary* cross_validation = nullptr);

/// A width x height BGR heat map of where camera `camera`'s accepted corners fell (blurred
/// counts, JET colour map, black where none).
cv::Mat CoverageHeatMap(const TakeDetections& detections, int camera);

/// A width x height BGR picture of a camera's residual map (CameraCalibrationStats): per cell an
/// arrow of the mean residual (projected - observed) scaled by arrow_px_per_px, on a grey cell
/// whose brightness grows with its corner count (black: no corners).
cv::Mat ResidualMapImage(const CameraCalibrationStats& stats, int width, int height,
                         double arrow_px_per_px = 100);

/// A top-down BGR plot (looking down world -z, x to the right; when the cameras' mean up direction
/// is more than 30 degrees from world z, as in a rig whose world is camera 0's frame, down that
/// direction instead) of the camera centres, their viewing directions
/// and names, and the board positions, `size_px` square.
cv::Mat TopDownPlot(const Rig& rig, const RigCalibrationSummary& summary, int size_px = 800);

/// Writes an image through a temporary file renamed into place.
bool WriteImageAtomic(const std::string& path, const cv::Mat& image, std::string* error);

}  // namespace mvcap
