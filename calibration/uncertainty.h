#pragma once
/// How well a rig calibration knows each camera: the covariance of the bundle adjustment's
/// parameters (ceres::Covariance at the solution), scaled by the residual variance, turned into
/// standard deviations of the intrinsics, of each camera's rotation and centre relative to the
/// gauge camera, a projection-uncertainty map at the working distance, and warnings that say what
/// to record when a camera is poorly constrained.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"

namespace ceres {
class Problem;
}

namespace mvcap {

/// How the frame-clustered (sandwich) covariance corrects each frame's residuals r_c for the
/// frame's own leverage H_cc on the fit (the fitted residuals are shrunk by what the frame itself
/// pulled the fit towards, so the plain sandwich claims too little where parameters rest on few
/// frames).
enum class ClusterCorrection {
  kNone,         ///< r_c as they are (the plain sandwich, CR1 without its scale factor)
  kUnbiased,     ///< (I - H_cc)^-1/2 r_c: unbiased when the errors are independent (CR2)
  kLeaveOneOut,  ///< (I - H_cc)^-1 r_c: the linearized leave-one-frame-out jackknife (CR3)
};

struct UncertaintyOptions {
  /// Compute the covariance after the bundle adjustment (costs one sparse QR of the Jacobian).
  bool enabled = true;
  /// A camera whose fx or fy standard deviation exceeds this percentage gets a warning.
  double max_focal_std_percent = 1.0;
  /// A camera whose accepted corners cover less than this fraction of the 10 x 10 image grid gets
  /// a warning (the distortion and principal point are then extrapolated over the rest).
  double min_coverage = 0.5;
  /// A camera whose board views are tilted less than this (median angle between the board normal
  /// and the optical axis) gets "tilt the board more" when its focal length is poorly known:
  /// fronto-parallel views leave focal length and distance interchangeable.
  double min_median_tilt_deg = 25.0;
  /// Per camera, report the frame-clustered (sandwich) covariance instead of the sigma^2-scaled
  /// one (reported as iid_* beside it) when it gives the larger fx variance: the errors of one
  /// frame are correlated on real rigs (time offsets, a bent board, rolling shutters), and the
  /// sigma^2-scaled covariance, which assumes independent corners, then claims too much; with
  /// few frames the clustered one is itself noisy and can claim too much instead.
  bool frame_clustered = true;
  /// The frame-clustered covariance's correction of each frame's residuals for its leverage.
  /// None by default: with the leave-one-frame-out correction the fixture's noise-draw test
  /// (tests/calibration/rig_calibrator_test) measures actual / reported 0.42-0.71, too cautious.
  ClusterCorrection cluster_correction = ClusterCorrection::kNone;
  /// Columns of the projection-uncertainty map (rows follow the aspect ratio).
  int map_columns = 32;
  /// Throws std::invalid_argument on out-of-range values.
  void Check() const;
};

/// The parameter blocks of one camera in the bundle adjustment. Blocks that the problem holds
/// constant (or does not hold) have zero covariance.
struct CameraParameterBlocks {
  double* intr = nullptr;         ///< fx, fy, cx, cy
  double* dist = nullptr;         ///< num_dist coefficients (block size max(num_dist, 1))
  double* q = nullptr;            ///< cam_from_world rotation, w x y z, QuaternionManifold
  double* t = nullptr;            ///< cam_from_world translation, m
  double* time_offset = nullptr;  ///< s (size 1)
  int num_dist = 5;
  double fixed_aspect = -1;  ///< > 0: fy = fixed_aspect * fx (intr[1] is unused)
};

/// Size of the per-camera parameter vector theta = [fx fy cx cy, dist (num_dist), rotation
/// tangent (3, the QuaternionManifold's delta of cam_from_world), t (3, m), time offset (s)].
inline int CameraThetaSize(int num_dist) { return 4 + num_dist + 7; }

/// What ComputeCameraCovariances works on: the cameras' blocks, global blocks (e.g. the board
/// warp; their covariance is returned too), and local groups coupled only to those and within
/// the group (a board pose's q and t), which are eliminated.
struct CovarianceBlocks {
  std::vector<CameraParameterBlocks> cameras;
  std::vector<double*> global;
  std::vector<std::vector<double*>> local;
};

/// The covariance of each camera's theta (unit variance per residual: multiply by sigma^2) at
/// `problem`'s current values: (J^T J)^-1 from the Jacobian Ceres evaluates (Problem::Evaluate,
/// robustified by the loss as the solve saw it, in the manifolds' tangent spaces), the local
/// groups eliminated by their Schur complement, the rest inverted over its well-determined
/// directions (a direction the data do not fix gets no variance rather than failing; with the
/// gauge and scale fixed there is none). This is the covariance ceres::Covariance computes;
/// its SPARSE_QR took about 25 s on an 8-camera, 200-frame rig where this takes well under one.
/// Constant blocks give zero rows and columns; fy follows fx when the aspect is fixed. Returns
/// false with a message when the Jacobian cannot be evaluated. robust_covariances (optional):
/// the clustered sandwich covariance A^-1 (sum_c J_c^T r_c r_c^T J_c) A^-1, a cluster being the
/// residuals of one local group (one frame's board pose) and each other residual block on its
/// own; absolute (no sigma^2), and it grows when the errors of a frame are correlated (a camera
/// out of sync, a bent board) where the sigma^2-scaled one cannot. correction: each cluster's
/// residuals r_c are corrected for its leverage H_cc = J_c A^-1 J_c^T (ClusterCorrection; each
/// direction's 1 - leverage floored at 0.1, where the cluster alone fixes a direction).
bool ComputeCameraCovariances(ceres::Problem* problem, const CovarianceBlocks& blocks,
                              int num_threads, std::vector<Eigen::MatrixXd>* covariances,
                              std::vector<Eigen::MatrixXd>* global_covariances,
                              std::vector<Eigen::MatrixXd>* robust_covariances,
                              ClusterCorrection correction, std::string* error);

struct CameraUncertainty {
  std::string name;
  double fx_std_px = 0, fy_std_px = 0, cx_std_px = 0, cy_std_px = 0;
  std::vector<double> dist_std;  ///< per coefficient, OpenCV order
  double focal_std_percent = 0;  ///< max(fx_std / fx, fy_std / fy) x 100
  /// RMS rotation angle of cam_from_world relative to the gauge camera (0 for the gauge), deg.
  double rotation_std_deg = 0;
  /// RMS distance of the camera centre in the gauge camera's frame (0 for the gauge), mm.
  double centre_std_mm = 0;
  double time_offset_std_ms = 0;
  /// The intrinsics were held fixed: their covariance in this solve is zero, and the std above
  /// are those of intrinsics_std_source when it is set (an intrinsics take), else 0.
  bool intrinsics_fixed = false;
  std::string intrinsics_std_source;
  double working_distance_m = 0;  ///< median depth of the board centre in its views
  double median_tilt_deg = 0;     ///< median board tilt against the optical axis
  double coverage = 0;            ///< fraction of the 10 x 10 image grid with a corner
  /// Projection uncertainty at the working distance: the worst-direction standard deviation
  /// (px) of the projection of a world point seen at the centre of each cell, row-major
  /// map_rows x map_cols over the image; the point is fixed in the gauge frame, so the camera's
  /// intrinsics and pose (and their correlation) both count (for the gauge camera only its
  /// intrinsics). NaN where the pixel's ray does not project back to it (the distortion model
  /// folds over); median and max are over the other cells.
  int map_cols = 0, map_rows = 0;
  std::vector<double> projection_std_px;
  double projection_std_median_px = 0, projection_std_max_px = 0;
  /// The covariance of theta (CameraThetaSize square) these figures come from.
  Eigen::MatrixXd covariance;
  /// The same figures from the sigma^2-scaled covariance (independent corners).
  double iid_fx_std_px = 0, iid_focal_std_percent = 0, iid_rotation_std_deg = 0,
         iid_centre_std_mm = 0;
  /// The sigma^2-scaled covariance of theta (CameraThetaSize square).
  Eigen::MatrixXd iid_covariance;
};

struct CalibrationUncertainty {
  bool computed = false;
  std::string message = "not computed";  ///< why not, when !computed
  /// The per-coordinate residual standard deviation the covariance was scaled with:
  /// sigma^2 = (sum of squared inlier residuals) / (residuals - free parameters), px.
  double sigma_px = 0;
  int residuals = 0, free_parameters = 0;
  std::string gauge_camera;
  bool frame_clustered = false;  ///< cameras' figures from the frame-clustered covariance
  std::vector<CameraUncertainty> cameras;
  /// One line each: the camera, what is poorly known, what to record.
  std::vector<std::string> warnings;
};

/// Standard deviations and the projection-uncertainty map of `camera` (its pose in the gauge
/// frame) from the covariance of its theta (CameraThetaSize(camera.dist.size()) square, already
/// scaled by sigma^2).
CameraUncertainty DescribeCameraUncertainty(const Camera& camera, const Eigen::MatrixXd& covariance,
                                            double working_distance_m,
                                            const UncertaintyOptions& options);

/// The warnings for the cameras of `u` (focal length above max_focal_std_percent, coverage below
/// min_coverage, too little tilt), each naming the camera and what to record.
std::vector<std::string> UncertaintyWarnings(const CalibrationUncertainty& u,
                                             const UncertaintyOptions& options);

/// A BGR picture of a camera's projection-uncertainty map, width x height: the map upsampled,
/// colour scale from 0 to max(scale_max_px, the map's maximum) (JET), with the scale written on it.
cv::Mat ProjectionUncertaintyImage(const CameraUncertainty& u, int width, int height,
                                   double scale_max_px = 0.5);

}  // namespace mvcap
