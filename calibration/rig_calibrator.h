#pragma once
/// Calibrating a whole rig from board detections, in named steps: per-camera intrinsics, per-view
/// PnP board poses, the view graph and its maximum spanning tree, initial poses along the tree,
/// image velocities (time offsets), one global Ceres bundle adjustment with outlier rounds, and
/// the floor frame.

#include <string>
#include <vector>

#include "calibration/board.h"
#include "calibration/board_detector.h"
#include "calibration/intrinsics.h"
#include "calibration/intrinsics_prior.h"
#include "calibration/relative_pose.h"
#include "calibration/rig.h"
#include "calibration/uncertainty.h"

namespace mvcap {

struct RigCalibrationOptions {
  IntrinsicsOptions intrinsics;  ///< model and initialization of every camera
  /// Refine the intrinsics in the bundle adjustment (per camera unless listed below).
  bool refine_intrinsics = true;
  /// Cameras (by name) whose intrinsics stay fixed at their initialization.
  std::vector<std::string> fixed_intrinsics;
  /// Known intrinsics: a camera of this rig with the same name (and image size) starts from its K
  /// and dist instead of calibrateCamera (its dist must have intrinsics.num_dist coefficients, or
  /// fewer: padded with zeros). Poses in it are ignored.
  Rig initial_intrinsics;
  /// Intrinsics with their covariance (from an intrinsics take): a camera with the same name
  /// (and image size) starts from them (before initial_intrinsics) and keeps them fixed
  /// (fix_prior_intrinsics) or is pulled towards them by a Gaussian prior in the bundle
  /// adjustment. Their dist must have intrinsics.num_dist coefficients.
  std::vector<IntrinsicsPrior> intrinsics_priors;
  bool fix_prior_intrinsics = true;
  /// A starting rig (e.g. another tool's result, caliscope's camera_array.toml): when it is not
  /// empty, every camera (by name) starts from its cam_from_world, taken relative to the first
  /// camera (the solve frame; metres), instead of the chain of per-frame relative poses along
  /// the spanning tree. Its intrinsics are not used (give them as initial_intrinsics too).
  /// CalibrateRig fails naming the camera when one is missing from it.
  Rig initial_poses;
  /// Huber loss scale, pixels.
  double loss_scale_px = 1.0;
  /// After a first solve, observations with a reprojection error above
  /// max(outlier_min_px, outlier_sigmas * robust sigma) are dropped and the problem re-solved.
  /// 0.5 px: on the rendered fixture the detections' median error is 0.08 px and the 1% above
  /// 0.5 px are corners pulled by nearby marker edges (with 1.0 px they stayed in and moved the
  /// principal points by up to 0.3 px more).
  double outlier_min_px = 0.5;
  double outlier_sigmas = 5.0;
  int outlier_rounds = 2;
  /// A per-frame PnP whose RMS exceeds this rejects the detection ("inconsistent geometry").
  double max_pnp_rms_px = 4.0;
  /// Each camera needs at least this many accepted board views.
  int min_frames_per_camera = 4;
  /// Each camera needs this many frames shared with the rest of the rig (its tree edge).
  int min_shared_frames = 2;
  /// World frame: -1 = camera 0's frame; N = the board at frame N lies on the floor (world
  /// origin at the board origin, x along the board's x, z up out of the printed side).
  int floor_frame = -1;
  /// Cameras that are not exactly synchronised (webcams, host timestamps) see a moving board at
  /// slightly different instants, which no rigid rig explains. When set, every camera but the
  /// first gets a constant offset (s) added to its timestamps, estimated in the bundle adjustment:
  /// each corner is moved along its image velocity (from the same camera's neighbouring frames) to
  /// the frameset's mean capture time. Needs detections.timestamps_ns and a board that moves
  /// smoothly between frames (a take sampled from continuous motion, not scattered stills).
  bool estimate_time_offsets = false;
  double max_time_offset_s = 0.2;  ///< bound on every estimated |offset|
  /// A neighbouring frame further than this from the view (s) gives no image velocity.
  double max_velocity_gap_s = 0.4;
  /// Rolling shutters (needs estimate_time_offsets): every camera reads its rows one line time
  /// apart, so a corner on row y was seen line_time * (y - middle row) after the frame's time; one
  /// line time per camera is estimated in the bundle adjustment, bounded by max_readout_s over
  /// the image height (a negative one reads bottom to top).
  bool estimate_rolling_shutter = false;
  double max_readout_s = 0.1;
  /// A printed board is not flat: estimate one warp for the whole take, each corner moved along
  /// the board's z by w_x (1 - u^2) + w_y (1 - v^2), u and v its position across the board
  /// scaled to [-1, 1] (w > 0: the centre bulges away from the printed side, towards +z).
  bool estimate_board_warp = false;
  int max_iterations = 200;
  int num_threads = 2;
  /// The covariance of the final solve and the warnings drawn from it.
  UncertaintyOptions uncertainty;
  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
};

struct CameraCalibrationStats {
  std::string name;
  double rms_px = 0;             ///< final bundle-adjustment RMS over its inlier corners
  double intrinsics_rms_px = 0;  ///< calibrateCamera RMS of its initialization
  /// Which intrinsics were used: "calibrated from this take", "given, refined", "given, fixed",
  /// "<prior source>, fixed" or "<prior source>, prior".
  std::string intrinsics_source;
  int frames_used = 0;      ///< board views in the bundle adjustment
  int frames_rejected = 0;  ///< detections rejected (detector or PnP)
  int observations = 0;     ///< inlier corners
  int outliers = 0;         ///< corners dropped by outlier rejection
  double coverage = 0;      ///< fraction of a 10 x 10 image grid holding an inlier corner
  /// Estimated offset added to this camera's timestamps (estimate_time_offsets; the first
  /// camera's is 0 by definition), ms.
  double time_offset_ms = 0;
  /// Estimated readout time, top row to bottom row (estimate_rolling_shutter), ms, and its std.
  double readout_ms = 0, readout_std_ms = 0;
  /// Mean residual (projected - observed, px) of the inlier corners per cell of a
  /// residual_map_cols x residual_map_rows grid over the image (row-major; 0 where none), with the
  /// corner count per cell; systematic_rms_px is the count-weighted RMS of the cell means over
  /// cells with at least 3 corners (what a model error leaves; pure noise averages out).
  int residual_map_cols = 0, residual_map_rows = 0;
  std::vector<Eigen::Vector2d> residual_map_px;
  std::vector<int> residual_map_count;
  double systematic_rms_px = 0;
};

struct CameraPairStats {
  int a = 0, b = 0;         ///< camera indices
  int co_observations = 0;  ///< frames where both saw the board
  bool in_spanning_tree = false;
  /// Final reprojection RMS over the inlier corners of both cameras at their shared frames, px
  /// (a pair well above its cameras' own RMS points at a bad relative pose or shared frame).
  double rms_px = 0;
  /// The solved relative pose b_from_a: its rotation angle (deg) and baseline (m).
  double rotation_deg = 0, baseline_m = 0;
  /// The per-frame relative poses (from each frame's PnP poses) around the solved one: how many
  /// agree with it (RelativePoseConsensusOptions' thresholds) and their median deviation.
  RelativePoseSpread candidates;
};

/// How CalibrateRig ended.
enum class RigCalibrationTermination {
  kNotRun,          ///< CalibrateRig was not called
  kConverged,       ///< the bundle adjustment converged (Ceres CONVERGENCE)
  kIterationLimit,  ///< the bundle adjustment stopped at max_iterations (NO_CONVERGENCE)
  kSolverEnded,     ///< Ceres ended otherwise with a usable solution (USER_SUCCESS; see message)
  kFailed,          ///< a camera, the view graph, the solve or the floor frame failed (see message)
};

/// A short stable name: "not run", "converged", "iteration limit", "solver ended", "failed".
const char* TerminationName(RigCalibrationTermination termination);

struct RigCalibrationSummary {
  bool success = false;
  RigCalibrationTermination termination = RigCalibrationTermination::kNotRun;
  /// kFailed: one line naming the camera or frame and what to do; otherwise Ceres' message.
  std::string message = "CalibrateRig was not called.";
  double initial_cost = 0, final_cost = 0;  ///< Ceres costs (0.5 * sum of robustified squares)
  double rms_px = 0;                        ///< all cameras, inlier corners
  int num_residuals = 0, iterations = 0;
  double solve_time_s = 0;
  std::vector<CameraCalibrationStats> cameras;
  std::vector<CameraPairStats> pairs;
  /// Frames with a board pose, and world_from_board for each (same order).
  std::vector<int> board_frames;
  std::vector<Rigid3d> world_from_board;
  bool time_offsets_estimated = false;
  bool rolling_shutter_estimated = false;
  bool board_warp_estimated = false;
  Eigen::Vector2d board_warp_m = Eigen::Vector2d::Zero();      ///< w_x, w_y (estimate_board_warp)
  Eigen::Vector2d board_warp_std_m = Eigen::Vector2d::Zero();  ///< their standard deviations
  /// Where the cameras' starting poses came from: "spanning tree" (per-frame relative poses
  /// chained from the first camera) or "given rig" (options.initial_poses).
  std::string initial_poses_source;
  int weakest_camera = -1;         ///< highest rms_px (ties: the first such camera)
  std::string ceres_brief_report;  ///< ceres::Solver::Summary::BriefReport() of the last solve
  /// Standard deviations of every camera's parameters relative to the gauge camera (the first),
  /// the projection-uncertainty maps and the warnings (options.uncertainty).
  CalibrationUncertainty uncertainty;
  /// The termination as a phrase: "converged", "stopped at the iteration limit", "ended
  /// (<Ceres message>)", or the failure message.
  std::string TerminationText() const;
  /// One paragraph: result, RMS overall and per camera, and the weakest camera with why.
  std::string BriefReport() const;
};

/// Calibrates every camera of `detections` (intrinsics and cam_from_world) into `rig` (same camera
/// order and names). Returns false with one line naming the camera and what to do when a camera
/// never sees the board, has too few views, shares no frames with the others, or the solve fails.
bool CalibrateRig(const Board& board, const TakeDetections& detections,
                  const RigCalibrationOptions& options, Rig* rig, RigCalibrationSummary* summary,
                  std::string* error);

}  // namespace mvcap
