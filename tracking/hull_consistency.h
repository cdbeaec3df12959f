#pragma once
/// Multi-view consistency of silhouettes: keep what the other views confirm.
///
/// The voxels of a world box (fixed over the take; world frame, z up, metres) are projected once
/// into every camera, at 1/`mask_scale` of the image resolution. For one frame's masks a voxel is
/// occupied when its centre falls inside the silhouette in at least `min_views` cameras (fewer
/// than all, so a hole in one view does not carve the body). Each mask is then
///  1. closed (`close_px`: gaps and holes narrower than 2 close_px, e.g. the torso a stable
///     background kept where the performer stood still),
///  2. cut to the projection of the occupied voxels, dilated by one voxel's footprint plus one
///     pixel (at 1/mask_scale): reflections in a glossy floor, background people and ghosts that
///     no other view confirms go away, and the closing cannot reach outside the hull,
///  3. reduced to the performer's components with enclosed holes up to `hole_fraction` of the
///     area filled (KeepPerformer, silhouette.h).
/// A voxel that projects behind a camera or outside its image gets no vote from it; nor does a
/// camera whose mask is empty (no data: a missing frame), whose mask is left empty.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "tracking/silhouette.h"

namespace mvcap {

struct HullConsistencyOptions {
  /// Edge length of the cubic voxels, m.
  double voxel_m = 0.03;
  /// Masks are tested at 1/mask_scale resolution (INTER_AREA; a voxel's pixel counts as inside
  /// when more than a quarter of the full-resolution pixels it covers are); >= 1.
  int mask_scale = 4;
  /// Views that must see a voxel inside their silhouette; 0 = max(2, #cameras - 1).
  int min_views = 0;
  /// Closing radius before the cut, full-resolution pixels; 0 = none.
  int close_px = 20;
  /// After the cut, enclosed holes smaller than this fraction of the kept area are filled and
  /// only the performer's components kept (KeepPerformer with `keep`); 0 = neither.
  double hole_fraction = 0.1;
  /// Component rules of that last step (its max_hole_fraction is replaced by hole_fraction).
  SilhouetteOptions keep;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

/// How FindHullBox looks for the performer.
struct HullBoxOptions {
  /// The search box (world, m): the whole capture floor, floor to above the tallest head.
  Eigen::Vector3d search_min_m{-3, -3, 0};
  Eigen::Vector3d search_max_m{3, 3, 2.4};
  /// Voxel of the coarse hull, m, and its mask scale.
  double coarse_voxel_m = 0.06;
  int mask_scale = 4;
  /// The box: the median x and y of the coarse hull's voxels +- half_width_m, z from 0 (floor)
  /// to height_m.
  double half_width_m = 1.1;
  double height_m = 2.3;

  void Check() const;
};

/// What FindHullBox found.
struct HullBox {
  Eigen::AlignedBox3d box;            ///< world, m
  Eigen::Vector2d centre_xy_m{0, 0};  ///< median x, y of the coarse hull's voxels
  int coarse_voxels = 0;              ///< voxels inside the silhouettes of every view
  double top_m = 0;                   ///< highest coarse voxel's centre + half a voxel, m
};

/// The performer's box from one frame's masks: the coarse hull on which *every* view agrees
/// (masks[c] CV_8U, nonzero inside, cameras[c]'s size; an empty one leaves the hull empty). Returns
/// false with "frame <frame>: ..." in `error` when that hull is empty (no performer, or views that
/// disagree). Throws std::invalid_argument on a count/size/type mismatch.
bool FindHullBox(const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                 const HullBoxOptions& options, int frame, HullBox* box, std::string* error);

class HullConsistency {
 public:
  /// Precomputes the voxels of `box` (world, m; cells of options.voxel_m from box.min(), the
  /// last ones may stick out of box.max()) and their pixels in every camera. Cost: #voxels x
  /// #cameras projections (2.2 x 2.2 x 2.3 m at 3 cm: 0.4 M voxels). Throws std::invalid_argument
  /// on no cameras, an empty box or invalid options.
  HullConsistency(const std::vector<Camera>& cameras, const Eigen::AlignedBox3d& box,
                  const HullConsistencyOptions& options);

  int num_voxels() const { return static_cast<int>(centres_.size()); }
  /// Centre of voxel v (world, m); 0 <= v < num_voxels(), else throws.
  Eigen::Vector3d VoxelCentre(int v) const;
  /// The views a voxel needs (options.min_views resolved).
  int min_views() const { return min_views_; }

  /// Indices of the voxels inside the silhouettes of at least `min_views` cameras (masks[c]
  /// CV_8U, nonzero inside, cameras[c]'s size, or empty: no vote). Throws std::invalid_argument on
  /// a count/size/type mismatch.
  std::vector<int> Occupied(const std::vector<cv::Mat>& masks, int min_views) const;

  /// Closes, cuts and cleans every mask in place (see the file comment); returns per camera the
  /// fraction of the input silhouette's pixels removed (negative when closing and hole filling
  /// added more than the cut removed; 0 for an empty input). Throws as Occupied().
  std::vector<double> Apply(std::vector<cv::Mat>* masks) const;

 private:
  void CheckMasks(const std::vector<cv::Mat>& masks) const;

  std::vector<Camera> cameras_;
  HullConsistencyOptions options_;
  int min_views_ = 2;
  std::vector<Eigen::Vector3d> centres_;
  std::vector<std::vector<int>> pixels_;  // [camera][voxel] -> pixel index at 1/scale, -1 none
};

}  // namespace mvcap
