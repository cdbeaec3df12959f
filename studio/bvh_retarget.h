#pragma once
/// Drives the studio's standard-joint skeleton from a motion-capture BVH by limb directions:
/// every bone of the body points where the corresponding BVH bone points, the body keeps its
/// own segment lengths, and the root path is the BVH's scaled by the ratio of leg lengths
/// (docs/conventions.md: world z up, metres, floor z = 0).
///
/// The BVH's joints are matched to the standard joints by name (deform/joint_names.h), so CMU's
/// ASF conversions ("LeftUpLeg", "LeftArm", 94_01 / 01_01) and the Daz-friendly ones ("lThigh",
/// "lShldr", 14_19) both work. A BVH without toe joints (Daz) takes the foot's End Site as toe.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/bvh.h"
#include "deform/skeleton.h"

namespace mvcap {

struct BvhRetargetOptions {
  /// File units and axes -> world metres (BVH y up, facing +z -> z up, facing +y). The scale
  /// does not change the result: directions are unit-free and the root path is rescaled by the
  /// leg-length ratio.
  BoneTemplateOptions axes;
  /// Centre the bounding box of the root's xy path over the retargeted frames on the origin.
  bool center_xy = true;
  /// Throws std::invalid_argument on invalid axes.
  void Check() const;
};

/// Figures of one retargeting.
struct BvhRetargetSummary {
  double leg_scale = 0;  ///< body leg length / BVH leg length (hip to ankle, mean of both sides)
  double root_path_extent_m = 0;       ///< largest xy extent of the retargeted root path
  double max_direction_error_deg = 0;  ///< worst angle between a body limb bone and the BVH's
  std::string BriefReport() const;
};

/// For each standard joint the BVH joint index that plays its role (-1: none). Toes missing
/// from the names fall back to the ankle joint's End Site, a chest missing from them to the
/// neck's parent joint (when it is neither the spine nor the pelvis). Returns false with a
/// message naming the first required joint (all but the toes) the BVH lacks.
bool MatchBvhStandardJoints(const BvhMotion& motion, std::vector<int>* match, std::string* error);

/// Standard joint positions of BVH frame `frame` (#19 x 3 world metres under options.axes; NaN
/// rows where match is -1). Throws std::invalid_argument on a frame out of range.
Eigen::MatrixX3d BvhStandardJoints(const BvhMotion& motion, const std::vector<int>& match,
                                   int frame, const BoneTemplateOptions& axes);

/// The pose of the standard `skeleton` whose bones point along `target`'s (#19 x 3 world
/// positions, NaN rows allowed): pelvis and chest take the full frame spanned by their up bone
/// (to chest, to neck) and the left-right line of their children (hips, shoulders); every other
/// joint turns by the smallest rotation that takes its bone, as carried by its parent, onto the
/// target direction; leaves, bones shorter than 1 cm in the target and bones to a NaN joint keep
/// the parent's rotation. The root is placed at `pelvis_in_world`.
Pose PoseFromJointDirections(const Skeleton& skeleton, const Eigen::MatrixX3d& target,
                             const Eigen::Vector3d& pelvis_in_world);

/// Retargets BVH frames `frames` onto `skeleton` (the standard 19 joints): directions by
/// PoseFromJointDirections, the pelvis's xy at its BVH position times the leg-length ratio
/// (centred with center_xy), its height such that the lowest ankle or toe joint is as far above
/// its rest height as the BVH's lowest is above the lowest it reaches over `frames`, scaled by
/// the same ratio: where the BVH's feet touch its floor the body's touch z = 0, whatever its
/// proportions, and jumps keep their (scaled) height.
/// Returns false with a message when the BVH lacks a required joint; throws
/// std::invalid_argument on a frame out of range or a non-standard skeleton.
bool RetargetBvh(const BvhMotion& motion, const Skeleton& skeleton, const std::vector<int>& frames,
                 const BvhRetargetOptions& options, std::vector<Pose>* poses,
                 BvhRetargetSummary* summary, std::string* error);

/// The first BVH frame of the window of `count` frames taken every `step` frames whose mean
/// wrist and ankle speed is the largest (the fastest part of a motion), among the windows in
/// which no joint jumps more than half a leg length in one step (a T-pose frame spliced before
/// the motion, a glitch of the file); 0 when every window has a jump. Requires
/// (count - 1) * step < frames in the file (else std::invalid_argument).
int FastestBvhWindow(const BvhMotion& motion, const std::vector<int>& match, int count, int step,
                     const BoneTemplateOptions& axes);

}  // namespace mvcap
