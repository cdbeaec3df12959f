#pragma once
/// Silhouettes of one instant seen by several cameras: each camera's pixels are classified
/// against its background (SilhouetteExtractor), the classes are re-decided by the multi-view
/// floor test when the cameras are calibrated (floor_shadow.h), and each camera's mask is
/// segmented from its classes.

#include <memory>
#include <optional>
#include <vector>

#include "calibration/camera.h"
#include "tracking/background_model.h"
#include "tracking/floor_shadow.h"
#include "tracking/silhouette.h"

namespace mvcap {

class MultiViewSilhouettes {
 public:
  /// One background per camera; `cameras` is empty (no calibration: every camera on its own) or
  /// holds the calibrated camera of every background, same order and image sizes. The floor
  /// test runs when options.floor_shadow.enabled and there are at least two cameras. Throws
  /// std::invalid_argument on invalid options, a count or size mismatch.
  MultiViewSilhouettes(const std::vector<BackgroundModel>& backgrounds,
                       const std::vector<Camera>& cameras, const SilhouetteOptions& options);

  /// The silhouette of every camera's frame (`frames[i]` CV_8UC3 of its background's size, or
  /// empty when the camera has no frame: its mask stays empty and it gives no floor votes).
  /// `masks` gets CV_8U 0/255 masks; `found[i]` (optional) is SilhouetteExtractor::Extract's
  /// result, `stats` (optional) the per-camera statistics, `floor` (optional) what the floor
  /// test changed. Not thread-safe (reuses per-camera work images); cameras run in parallel.
  void Extract(const std::vector<cv::Mat>& frames, std::vector<cv::Mat>* masks,
               std::vector<int>* found = nullptr, std::vector<SilhouetteStats>* stats = nullptr,
               std::vector<FloorShadowStats>* floor = nullptr);

  int num_cameras() const { return static_cast<int>(extractors_.size()); }
  bool uses_floor_test() const { return floor_.has_value(); }

 private:
  std::vector<std::unique_ptr<SilhouetteExtractor>> extractors_;
  std::optional<FloorShadowTest> floor_;
  std::vector<PixelClasses> classes_;  // per camera, reused
};

}  // namespace mvcap
