#pragma once
/// Per-segment shape of a template body: segment lengths and girths adapted to the performer on
/// the first frames of a take.
///
/// A segment is named by the joint whose frame it rides with (docs/conventions.md). Its bone axis
/// a_j is the unit rest offset of its first child (the pelvis: towards the spine; the chest:
/// towards the neck), or, for a leaf (head, wrists, toes), the unit rest offset of the joint
/// itself. A shape gives every segment a length scale L_j along a_j and a girth scale G_j
/// perpendicular to it. Applied at rest:
///  - joints: each child c of j moves to p'_c = p'_j + L_j (o.a_j) a_j + G_j (o - (o.a_j) a_j),
///    o = the child's rest offset, so the subtree moves with the bone (a wider chest also moves
///    the shoulders out, a wider pelvis the hips);
///  - vertices: x' = sum_k w_k A_k(x) with the skinning weights, where
///    A_j(x) = p'_j + L_j (d.a_j) a_j + G_j (d - (d.a_j) a_j), d = x - p_j. A_j maps every child
///    joint of j to its new place, so the blend is continuous across joints and the identity
///    shape returns the rest mesh exactly.
/// The result is a new SkinnedMesh (same topology, labels and weights) the tracker uses
/// unchanged.

#include <Eigen/Core>
#include <array>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "deform/skinned_mesh.h"
#include "tracking/pose_tracker.h"

namespace mvcap {

/// Length and girth scale per standard segment (index = StandardJoint), 1 = the template.
struct ShapeParams {
  std::array<double, kNumStandardJoints> length_scale;
  std::array<double, kNumStandardJoints> girth_scale;
  ShapeParams() {
    length_scale.fill(1.0);
    girth_scale.fill(1.0);
  }
  /// Throws std::invalid_argument if a scale is outside [0.5, 2] or not finite.
  void Check() const;
  /// "thigh_length=1.080 ..." for the groups of ShapeGroup that differ from 1 (or "identity").
  std::string BriefReport() const;
};

/// The symmetric parameter groups AdaptShape estimates (left = right; neck, head, hands and feet
/// stay at 1). Each group sets the listed scale of the listed segments.
enum class ShapeGroup : int {
  kTorsoLength,     ///< length of pelvis, spine, chest
  kTorsoGirth,      ///< girth of pelvis, spine, chest
  kThighLength,     ///< length of left_hip, right_hip
  kShinLength,      ///< length of left_knee, right_knee
  kLegGirth,        ///< girth of hips and knees
  kUpperArmLength,  ///< length of left_shoulder, right_shoulder
  kForearmLength,   ///< length of left_elbow, right_elbow
  kArmGirth,        ///< girth of shoulders and elbows
};
constexpr int kNumShapeGroups = 8;
/// "torso_length", "torso_girth", "thigh_length", ...
const std::string& ShapeGroupName(int group);
/// Sets every scale of a group to `value`.
void SetShapeGroup(int group, double value, ShapeParams* shape);
/// The value of a group (its first segment's scale).
double GetShapeGroup(int group, const ShapeParams& shape);

/// Applies `shape` to `body` at rest (see the file comment). `body` must have the standard
/// skeleton (19 joints in StandardJoint order); throws std::invalid_argument otherwise or if
/// shape.Check() fails. The root (pelvis) stays where it is.
SkinnedMesh ApplyShape(const SkinnedMesh& body, const ShapeParams& shape);

struct ShapeAdaptOptions {
  double min_scale = 0.8;      ///< lower bound of every group
  double max_scale = 1.25;     ///< upper bound of every group
  int downsample = 1;          ///< silhouettes compared at 1/n resolution (2 biases the thin
                               ///< limbs' girths by 2-4% on the test scene)
  double initial_step = 0.08;  ///< first coordinate-search step (scale units)
  double min_step = 0.005;     ///< the search stops when the step halves below this
  int max_evaluations = 400;   ///< cap on cost evaluations per search round
  /// Pose re-fits: after each shape search the poses are re-tracked (PoseTracker::SetPose +
  /// Track on the same frame) and the shape searched again (0 = poses held fixed). The poses
  /// tracked with the template compensate for its shape (pointed feet reach for longer legs), so
  /// a search with them fixed recovers only part of the difference; the re-fit therefore uses
  /// the last search's change extrapolated by `refit_overshoot` (0 = the adapted shape itself).
  /// The best (shape, poses) over the rounds is returned.
  int refit_rounds = 2;
  double refit_overshoot = 1.0;
  TrackerOptions tracker;  ///< for the pose re-fits (measure_iou is turned off)
  int threads = 2;         ///< worker threads over cameras

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

enum class ShapeAdaptTermination {
  kNotRun,           ///< AdaptShape has not run (or failed)
  kConverged,        ///< the coordinate search reached min_step without improving
  kEvaluationLimit,  ///< max_evaluations was reached first
};

/// "not run", "converged", "evaluation limit".
const char* TerminationName(ShapeAdaptTermination termination);

struct ShapeAdaptSummary {
  ShapeAdaptTermination termination = ShapeAdaptTermination::kNotRun;
  ShapeParams shape;
  int frames = 0, evaluations = 0;
  /// Mean IoU over the used (frame, camera) pairs at 1/downsample, with the template and the
  /// given poses, and with the adapted body and the final poses.
  double initial_iou = 0, final_iou = 0;
  double seconds = 0;
  std::string BriefReport() const;
};

/// Estimates the performer's shape from the first frames: a coordinate search over the
/// kNumShapeGroups symmetric groups (within [min_scale, max_scale], step halving from
/// initial_step to min_step) minimizing the mean of 1 - IoU of the shaped body's silhouette
/// against `masks` over every frame and camera, with the poses held fixed; then, for
/// `refit_rounds`, the poses are re-fitted (see ShapeAdaptOptions::refit_rounds) and the search
/// repeated from the last shape with a quarter of the first step.
/// @param[in] body     the template (standard skeleton)
/// @param[in] cameras  full-resolution calibrations, one per mask column
/// @param[in] masks    #frames lists of one CV_8U mask per camera (nonzero inside; an empty or
///                     all-zero Mat skips that camera in that frame)
/// @param[in,out] poses #frames pose parameters of PoseSpace::Standard(body.skeleton), e.g.
///                     tracked with the unadapted template; on return the re-fitted poses
/// Returns false with one line when there is no frame, a size mismatch, or no usable mask.
/// Throws std::invalid_argument on invalid options.
bool AdaptShape(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                const std::vector<std::vector<cv::Mat>>& masks, std::vector<Eigen::VectorXd>* poses,
                const ShapeAdaptOptions& options, ShapeAdaptSummary* summary, std::string* error);

}  // namespace mvcap
