#pragma once
/// The multi-view floor test of shadow decisions (FloorShadowOptions in silhouette.h says what
/// it decides): for every pixel of every camera, the point where its ray meets the floor
/// (world z = 0) is looked up in the other cameras, and their brightness ratios there vote on
/// whether the pixel is a shadow on the floor or a body part in front of it.
///
/// The floor point of a pixel seen by another camera is precomputed per camera pair on a grid
/// (FloorShadowOptions::grid_step_px) and interpolated bilinearly: the floor-to-image mapping is
/// a homography (smooth under lens distortion too), so the interpolation error stays far below
/// a pixel.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "calibration/camera.h"
#include "tracking/silhouette.h"

namespace mvcap {

/// What one application changed in one camera.
struct FloorShadowStats {
  int to_foreground_px = 0;  ///< shadow pixels the other cameras contradicted
  int to_shadow_px = 0;      ///< foreground pixels the other cameras confirmed as floor shadow
};

/// The floor test for a fixed set of calibrated cameras. Thread-compatible: Apply() is const.
class FloorShadowTest {
 public:
  /// `cameras`: calibrated (world frame, z up, floor z = 0), in the order of the classes Apply()
  /// gets. Throws std::invalid_argument on invalid options or fewer than two cameras.
  FloorShadowTest(const std::vector<Camera>& cameras, const FloorShadowOptions& options,
                  double shadow_min_brightness);

  /// Re-labels (*classes)[c].labels for every camera c (PixelClasses of each camera's frame of
  /// one instant; an entry with empty labels, a missing frame, neither votes nor is changed).
  /// `stats` (optional) gets one entry per camera. Throws std::invalid_argument when a
  /// non-empty entry's size differs from its camera's image size.
  void Apply(std::vector<PixelClasses>* classes, std::vector<FloorShadowStats>* stats) const;

  int num_cameras() const { return static_cast<int>(cameras_.size()); }

 private:
  // Per camera pair (c, o), row-major c * n + o: the pixel of camera o (CV_32FC2) seeing the
  // floor point of camera c's grid node (gx * step, gy * step); NaN where there is none.
  std::vector<cv::Mat> grids_;
  // Per camera, on the grid of grids_: 1 where the node's ray meets the floor inside the ring of
  // the cameras (horizontal distance from their mean centre at most the farthest camera's).
  std::vector<cv::Mat> on_stage_;
  std::vector<Camera> cameras_;
  FloorShadowOptions options_;
  double shadow_min_brightness_;
  // Fills on_stage_.
  void BuildStage();
  // Votes of the other cameras for camera c's pixels; re-labels `labels` (a copy of the input).
  void ApplyToCamera(int c, const std::vector<PixelClasses>& in, cv::Mat* labels,
                     FloorShadowStats* stats) const;
};

}  // namespace mvcap
