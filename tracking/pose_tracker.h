#pragma once
/// Marker-free pose tracking of a skinned template against multi-view silhouettes
/// (Carranza et al. 2003; de Aguiar et al. 2007, Sect. 4.2).
///
/// Per frame the tracker minimizes, over the 37 pose parameters of PoseSpace::Standard, the
/// disagreement between the template's silhouette and the image silhouettes of all cameras:
///  - inside term: every sampled template vertex, projected into a camera, should fall inside
///    the image silhouette; its residual is the distance transform of the silhouette's outside
///    (pixels at the fit resolution, bilinear, Huber-robustified);
///  - cover term: sampled points of the image silhouette's contour are matched to the nearest
///    template vertex on the template's projected outline (found by rasterizing the template),
///    residual = the offset along the image contour's normal in pixels (point to line, Huber;
///    the outline vertices are several pixels apart along the contour), so the template must
///    cover the silhouette;
///  - priors: temporal (towards a constant-velocity prediction), a weak rest prior on twists,
///    and hard anatomical limits (the step is projected onto them).
/// Solved by Levenberg-Marquardt (TrackerOptions::solver: hand-rolled, a dense 37x37 system per
/// iteration built directly as normal equations, or Ceres' on the same residuals with the
/// correspondences re-found by an EvaluationCallback; Jacobians by the chain rule from
/// forward-kinematics derivatives, correspondences re-found every iteration), hierarchically: root
/// and torso first, then all DoFs, at 1/fit_downsample resolution, then `refine_iterations` on all
/// DoFs at full resolution (distance transform and contour in a window around the silhouette). The
/// first frame is initialized from the visual hull (position) and a search over heading. After the
/// fit, the exact IoU of the template's silhouette with each camera's silhouette is measured with
/// the rasterizer at full resolution; when it falls below `failure_iou` in `failure_cameras` or
/// more cameras, the tracker re-initializes.

#include <Eigen/Core>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "deform/skinned_mesh.h"
#include "tracking/pose_space.h"

namespace mvcap {

struct TrackerOptions {
  int fit_downsample = 2;    ///< silhouettes and distance transforms at 1/n resolution
  int model_points = 700;    ///< template vertices sampled for the inside term
  int contour_points = 120;  ///< image contour samples per camera for the cover term
  int torso_iterations = 3;  ///< LM iterations on root + spine + chest
  int full_iterations = 5;   ///< LM iterations on all DoFs at 1/fit_downsample
  /// LM iterations on all DoFs at full resolution after the 1/fit_downsample fit (0 = none;
  /// only when fit_downsample > 1). Costs and Huber scales stay in fit pixels.
  int refine_iterations = 1;
  double inside_huber_px = 1.5;  ///< Huber scale of the inside residual, fit pixels (small:
                                 ///< a limb missing from a silhouette must not dominate)
  double cover_huber_px = 3.0;   ///< Huber scale of the cover residual, fit pixels
  double cover_weight = 16.0;    ///< weight of a cover residual relative to an inside residual
  /// Cover residual = the offset along the image contour's normal (point to line) instead of
  /// the 2-D offset to the matched outline vertex.
  bool cover_point_to_line = true;
  double temporal_rotation_weight = 20.0;       ///< per rad^2 from the prediction
  double temporal_translation_weight = 2000.0;  ///< per m^2 from the prediction
  double twist_rest_weight = 5.0;               ///< per rad^2 of twist away from rest
  /// Per m^2 of an arm's overlap with the torso (tracking/interpenetration.h; 0 = off).
  double interpenetration_weight = 2e5;
  double prediction_damping = 0.7;  ///< fraction of the last velocity carried into the prediction
  /// A camera fails in a frame when its IoU is below `failure_iou` or, once the camera has
  /// `failure_window` frames of history, instead when it is more than `failure_iou_drop` below
  /// the median of its last `failure_window` IoUs: each camera is judged against its own
  /// level, so footage whose silhouettes never reach failure_iou (a different body, soft
  /// shadows) is not re-initialized on every frame, and a fit that settles at IoU 0.85 where
  /// the camera had 0.96 (legs the wrong way round) is a failure.
  double failure_iou = 0.75;
  double failure_iou_drop = 0.1;
  int failure_window = 10;
  int failure_cameras = 2;  ///< failures in this many cameras trigger re-initialization
  /// Recovery after a failure: besides the re-initialization from the visual hull, fit from
  /// the previous frame's pose (no velocity) and from the tracked pose with the left and right
  /// arms, legs or both swapped, and keep the start whose fit has the best mean IoU
  /// (false: the re-initialization alone).
  bool recovery_hypotheses = true;
  /// An arm lost in the rest of the body (its place in the silhouettes left uncovered, the arm
  /// itself inside another part's projection, where the silhouettes cannot move it): when the
  /// share of silhouette pixels within an arm's reach that the template leaves uncovered exceeds
  /// `hidden_arm_share` (over all cameras, at the frame's last correspondences), the arm is
  /// refitted from canonical starts (hanging, forward, back, out, raised, forearm forward, half
  /// bent) and the start with the lowest cost is kept. At initialization both arms are, in
  /// every combination. 0 = off. (A well-placed arm leaves under 1% uncovered; an arm that has
  /// lost its place 1.5-4% on the development takes.)
  double hidden_arm_share = 0.015;
  int heading_steps = 12;           ///< headings tried at initialization (360 / n degrees apart)
  double hull_voxel_m = 0.05;       ///< visual hull voxel size
  double hull_half_extent_m = 3.0;  ///< hull search volume: |x|, |y| <= this, 0 <= z <= 2.5 m
  bool measure_iou = true;          ///< rasterize at full resolution after each frame
  int threads = 2;                  ///< worker threads over cameras (1 = serial)
  /// The per-frame least-squares solver, on the same residuals and priors: the hand-rolled
  /// Levenberg-Marquardt (one dense A x A system per iteration, built directly as normal
  /// equations) or Ceres' (tracking/refreshed_least_squares.h: one residual block per model
  /// point and contour sample, matches refreshed by an EvaluationCallback, bounds for the limits).
  enum class Solver { kHandRolled, kCeres };
  Solver solver = Solver::kHandRolled;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

/// How PoseTracker::Track ended on one frame.
enum class TrackTermination {
  kNotRun,         ///< Track has not run
  kTracked,        ///< fitted from the prediction
  kInitialized,    ///< the first frame: fitted from the visual hull
  kReinitialized,  ///< a failure fixed by a new start from the visual hull
  kRecovered,      ///< a failure fixed by another start (see TrackFrameSummary::recovery)
  kNoSilhouettes,  ///< no camera had a usable silhouette; the pose is unchanged
};

/// The stable name report.json's "state" uses: "not run", "tracked", "initialized",
/// "reinitialized", "recovered", "no silhouettes".
const char* TerminationName(TrackTermination termination);

/// What happened in one frame.
struct TrackFrameSummary {
  TrackTermination termination = TrackTermination::kNotRun;
  /// After a failure: the start kept ("tracked" when none was better, "previous pose",
  /// "swap arms", "swap legs", "swap arms and legs", "visual hull"); empty otherwise.
  std::string recovery;
  double recovery_seconds = 0;           ///< wall clock spent on the failure's hypotheses
  std::vector<std::string> hidden_arms;  ///< arms refitted from canonical starts ("left arm")
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  std::vector<double> iou;           ///< per camera (tracker order), NaN for a skipped camera
  std::vector<std::string> skipped;  ///< "cam03: empty silhouette", "cam05: missing frame"
  double silhouette_seconds = 0, fit_seconds = 0, iou_seconds = 0;  ///< wall clock per stage

  /// Mean of the finite IoUs (NaN if none).
  double MeanIoU() const;
  /// False when no camera could be used.
  bool IsSolutionUsable() const {
    return termination != TrackTermination::kNotRun &&
           termination != TrackTermination::kNoSilhouettes;
  }
  std::string BriefReport() const;
};

/// What the tracker carries from one frame to the next: the pose, the pose before it (the
/// velocity of the prediction) and the per-camera IoU histories of the failure test. A tracker
/// given the state another tracker had after frame f tracks frame f + 1 as that tracker would.
struct TrackerState {
  Eigen::VectorXd params;           ///< pose parameters after the frame (#D)
  Eigen::VectorXd previous_params;  ///< the prediction's previous pose (#D), when has_previous
  bool has_previous = false;
  std::vector<std::vector<double>> iou_history;  ///< per camera (tracker order), oldest first
};

class PoseTracker {
 public:
  /// Precompute: samples the template, builds the pose space. `cameras` are the full-resolution
  /// calibrations the masks come from (tracker order). Throws std::invalid_argument on invalid
  /// options, an empty camera list, or a template that is not a standard skeleton.
  PoseTracker(const SkinnedMesh& body, const std::vector<Camera>& cameras,
              const TrackerOptions& options);
  ~PoseTracker();
  PoseTracker(const PoseTracker&) = delete;
  PoseTracker& operator=(const PoseTracker&) = delete;

  /// Per-frame solve. `masks`: one per camera, CV_8U of the camera's image size, nonzero inside
  /// the silhouette; an empty Mat marks a missing frame, an all-zero one an empty silhouette:
  /// both skip that camera (listed in the summary). The first frame (or the first after Reset())
  /// is initialized from the visual hull and a heading search, unless SetPose() gave a pose.
  /// Throws std::invalid_argument on a wrong number of masks or a size/type mismatch.
  TrackFrameSummary Track(const std::vector<cv::Mat>& masks);

  /// Starts (or continues) from this pose: parameters of space() (#D).
  void SetPose(const Eigen::VectorXd& params);
  /// Forgets the motion: the next Track() initializes again.
  void Reset();
  /// The state after the last Track() (or SetPose/SetState).
  TrackerState State() const;
  /// Continues from `state` as if this tracker had tracked the frames that led to it. Throws
  /// std::invalid_argument on a parameter count other than space().num_dofs() or more IoU
  /// histories than cameras.
  void SetState(const TrackerState& state);

  const PoseSpace& space() const;
  /// Current pose parameters (#D), after the last Track().
  const Eigen::VectorXd& params() const;
  Pose pose() const;
  /// Template vertices in the current pose, world #V x 3 (LBS).
  Eigen::MatrixX3d Vertices() const;
  /// Standard joint positions in the current pose, world #J x 3.
  Eigen::MatrixX3d Joints() const;
  const SkinnedMesh& body() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// IoU of the template (vertices V, faces F) rendered into `camera` against `mask` (CV_8U of
/// the camera's size, nonzero inside). NaN when `mask` is empty (missing camera).
double SilhouetteIoU(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                     const cv::Mat& mask);

/// Re-fits every frame's pose with `shaped` (PoseTracker with `tracker_options`, the exact IoU
/// not measured), each from its previous pose in `poses` (PoseSpace::Standard parameters);
/// frames without a usable solution keep theirs. masks: #frames lists of one CV_8U mask per
/// camera, as for AdaptShape.
void RefitPoses(const SkinnedMesh& shaped, const std::vector<Camera>& cameras,
                const std::vector<std::vector<cv::Mat>>& masks,
                const TrackerOptions& tracker_options, std::vector<Eigen::VectorXd>* poses);

}  // namespace mvcap
