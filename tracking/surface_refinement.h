#pragma once
/// The performer's surface beyond segment lengths and girths: a smooth offset of every template
/// vertex along its rest normal, fitted to the silhouettes' outlines on a few tracked frames.
///
/// Per round, every (frame, camera) pair is looked at with the poses held fixed. A vertex is on
/// the model's outline in a view when its posed normal is nearly perpendicular to the viewing
/// ray and the pixel `outline_probe_px` beyond its projection, along the projected normal, is
/// outside the rasterized model. From that projection the silhouette mask is walked along the
/// projected normal to its edge: outward while inside the mask (the body is wider there: grow),
/// inward while outside (narrower: shrink), at most `max_offset_m` in image terms. The distance,
/// in pixels, times depth / focal length, is one observation of the vertex's normal offset in
/// metres. A vertex's offset is the median of its observations (a badly tracked arm or a shadow
/// in one view does not move it); the offsets are diffused over the mesh (a screened
/// smoothing: observed vertices pulled towards their median, every vertex towards the mean of
/// its neighbours) and the rest vertices moved by them. The total offset of a vertex is kept
/// within +-max_offset_m.
///
/// The template keeps its skeleton, topology, labels and weights; only rest positions move.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "deform/skinned_mesh.h"
#include "tracking/pose_tracker.h"

namespace mvcap {

struct SurfaceRefineOptions {
  int rounds = 6;                 ///< observe-and-move rounds
  double max_offset_m = 0.05;     ///< bound on a vertex's total offset, either way
  double outline_cos = 0.35;      ///< |normal . ray| below this: an outline candidate
  double outline_probe_px = 2.0;  ///< beyond the outline the model must be empty this far out
  int min_observations = 2;       ///< a vertex moves from its own data only with this many
  int smoothing_iterations = 30;  ///< Jacobi sweeps of the screened smoothing
  double data_weight = 1.0;       ///< weight of an observed vertex's median against one neighbour
  double step = 0.8;              ///< share of the smoothed offset applied per round
  int threads = 2;                ///< worker threads over cameras
  /// RefineSurfaceAndPoses only: fits of the surface, the poses re-fitted between them
  /// (1 = one fit in the given poses).
  int pose_rounds = 3;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

struct SurfaceRefineSummary {
  enum class Termination { kNotRun, kConverged, kNoObservations };
  Termination termination = Termination::kNotRun;
  int rounds = 0;
  int observed_vertices = 0;  ///< vertices with min_observations in the last round
  /// Mean IoU over the used (frame, camera) pairs, before and after.
  double initial_iou = 0, final_iou = 0;
  double rms_offset_m = 0, max_abs_offset_m = 0;  ///< over all vertices, at the end
  double seconds = 0;
  /// "surface refined: 6 rounds, IoU 0.81 -> 0.84, offsets rms 6.1 mm, max 30.0 mm, ..."
  std::string BriefReport() const;
};

/// Fits the normal offsets (see the file comment) and returns the refined template.
/// @param[in] body     the template (any skeleton; its mesh must be a closed triangle mesh for
///                     meaningful normals)
/// @param[in] cameras  full-resolution calibrations, one per mask column
/// @param[in] masks    #frames lists of one CV_8U mask per camera (nonzero inside; an empty Mat
///                     skips that camera in that frame)
/// @param[in] poses    #frames poses of body.skeleton (world frame), e.g. from AdaptShape
/// @param[out] refined the template with moved rest vertices (body itself when nothing was
///                     observed)
/// Returns false with one line on a size mismatch or no frame. Throws std::invalid_argument on
/// invalid options.
bool RefineSurface(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                   const std::vector<std::vector<cv::Mat>>& masks, const std::vector<Pose>& poses,
                   const SurfaceRefineOptions& options, SkinnedMesh* refined,
                   SurfaceRefineSummary* summary, std::string* error);

/// RefineSurface alternated with the poses, because on an outline a pose error and a surface
/// error look alike: options.pose_rounds times, the surface of `body` (always from `body`'s own
/// rest vertices, so max_offset_m bounds the total) is fitted in the current poses, and between
/// the fits every frame's pose is re-fitted with the refined body (RefitPoses with
/// `tracker_options`).
/// @param[in,out] params #frames pose parameters of PoseSpace::Standard(body.skeleton); on
///                       return the poses the last fit used
/// Other parameters, the result and the errors as for RefineSurface; `summary` is the last fit's.
bool RefineSurfaceAndPoses(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                           const std::vector<std::vector<cv::Mat>>& masks,
                           const TrackerOptions& tracker_options,
                           std::vector<Eigen::VectorXd>* params,
                           const SurfaceRefineOptions& options, SkinnedMesh* refined,
                           SurfaceRefineSummary* summary, std::string* error);

}  // namespace mvcap
