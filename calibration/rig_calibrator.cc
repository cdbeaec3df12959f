#include "calibration/rig_calibrator.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "calibration/distortion.h"
#include "calibration/relative_pose.h"

namespace mvcap {
namespace {

// One accepted board view of one camera.
struct View {
  int cam = 0;
  int frame = 0;
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> px;
  std::vector<bool> inlier;
  Rigid3d cam_from_board;
  // Time-offset model (zeros when off): per corner its image velocity, px/s, and acceleration,
  // px/s^2, and the frameset's reference time minus this camera's logged capture time, s.
  std::vector<Eigen::Vector2d> velocity_px_s, acceleration_px_s2;
  double dt_s = 0;
  double centre_row_px = 0;  // the image's middle row (rolling shutter: rows read from it)
};

// Reprojection of one board corner: board -> world -> camera -> pixels.
template <int kDistBlock>
struct CornerCost {
  CornerCost(const Eigen::Vector3d& x_in_board, const Eigen::Vector2d& observed, int num_dist,
             double fixed_aspect, const Eigen::Vector2d& velocity_px_s,
             const Eigen::Vector2d& acceleration_px_s2, double dt_s, double row_from_centre_px)
      : x_in_board(x_in_board),
        observed(observed),
        num_dist(num_dist),
        fixed_aspect(fixed_aspect),
        velocity_px_s(velocity_px_s),
        acceleration_px_s2(acceleration_px_s2),
        dt_s(dt_s),
        row_from_centre_px(row_from_centre_px) {}

  // The board pose is the one at the frameset's reference time; the corner was seen at the
  // camera's logged time plus its offset, so it is compared with the observation moved along its
  // image trajectory (velocity and acceleration) by s = reference - logged - offset. A rolling
  // shutter reads its rows one line time apart: the corner's row was read line_time * (row -
  // middle row) after the frame's (middle) time.
  template <typename T>
  bool operator()(const T* intr, const T* dist, const T* q_cam, const T* t_cam, const T* q_board,
                  const T* t_board, const T* time_offset_s, const T* line_time_s, const T* warp,
                  T* residual) const {
    // A bent board: the corner moves along the board's z by the two-parameter paraboloid.
    const T x[3] = {T(x_in_board.x()), T(x_in_board.y()),
                    T(x_in_board.z()) + warp[0] * T(warp_basis.x()) + warp[1] * T(warp_basis.y())};
    T x_in_world[3], x_in_cam[3];
    ceres::UnitQuaternionRotatePoint(q_board, x, x_in_world);
    for (int k = 0; k < 3; ++k) x_in_world[k] += t_board[k];
    ceres::UnitQuaternionRotatePoint(q_cam, x_in_world, x_in_cam);
    for (int k = 0; k < 3; ++k) x_in_cam[k] += t_cam[k];
    const T in[4] = {intr[0], fixed_aspect > 0 ? intr[0] * T(fixed_aspect) : intr[1], intr[2],
                     intr[3]};
    T px[2];
    ProjectInCam(in, dist, num_dist, x_in_cam, px);
    const T shift_s = T(dt_s) - time_offset_s[0] - line_time_s[0] * T(row_from_centre_px);
    const T half_s2 = T(0.5) * shift_s * shift_s;
    residual[0] = px[0] - (T(observed.x()) + T(velocity_px_s.x()) * shift_s +
                           T(acceleration_px_s2.x()) * half_s2);
    residual[1] = px[1] - (T(observed.y()) + T(velocity_px_s.y()) * shift_s +
                           T(acceleration_px_s2.y()) * half_s2);
    return true;
  }

  Eigen::Vector3d x_in_board;
  /// The board warp's basis at this corner: (1 - u^2, 1 - v^2), u and v the corner's position
  /// across the board scaled to [-1, 1].
  Eigen::Vector2d warp_basis = Eigen::Vector2d::Zero();
  Eigen::Vector2d observed;
  int num_dist;
  double fixed_aspect;
  Eigen::Vector2d velocity_px_s, acceleration_px_s2;
  double dt_s;
  double row_from_centre_px;
};

template <int kDistBlock>
CornerCost<kDistBlock>* NewCornerCost(const Eigen::Vector3d& X, const Eigen::Vector2d& warp_basis,
                                      const Eigen::Vector2d& obs, int num_dist, double fixed_aspect,
                                      const Eigen::Vector2d& velocity_px_s,
                                      const Eigen::Vector2d& acceleration_px_s2, double dt_s,
                                      double row_from_centre_px) {
  auto* cost = new CornerCost<kDistBlock>(X, obs, num_dist, fixed_aspect, velocity_px_s,
                                          acceleration_px_s2, dt_s, row_from_centre_px);
  cost->warp_basis = warp_basis;
  return cost;
}

// The board warp's basis at a corner of the board (see CornerCost::warp_basis).
Eigen::Vector2d WarpBasis(const Board& board, const Eigen::Vector3d& x_in_board) {
  const Eigen::Vector2d size = board.SizeM();
  const double u = 2 * x_in_board.x() / size.x() - 1, v = 2 * x_in_board.y() / size.y() - 1;
  return Eigen::Vector2d(1 - u * u, 1 - v * v);
}

ceres::CostFunction* MakeCost(int num_dist, const Eigen::Vector3d& X,
                              const Eigen::Vector2d& warp_basis, const Eigen::Vector2d& obs,
                              double fixed_aspect, const Eigen::Vector2d& velocity_px_s,
                              const Eigen::Vector2d& acceleration_px_s2, double dt_s,
                              double row_from_centre_px) {
  switch (num_dist) {
    case 0:
    case 1:
      return new ceres::AutoDiffCostFunction<CornerCost<1>, 2, 4, 1, 4, 3, 4, 3, 1, 1, 2>(
          NewCornerCost<1>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                           acceleration_px_s2, dt_s, row_from_centre_px));
    case 4:
      return new ceres::AutoDiffCostFunction<CornerCost<4>, 2, 4, 4, 4, 3, 4, 3, 1, 1, 2>(
          NewCornerCost<4>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                           acceleration_px_s2, dt_s, row_from_centre_px));
    case 5:
      return new ceres::AutoDiffCostFunction<CornerCost<5>, 2, 4, 5, 4, 3, 4, 3, 1, 1, 2>(
          NewCornerCost<5>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                           acceleration_px_s2, dt_s, row_from_centre_px));
    case 8:
      return new ceres::AutoDiffCostFunction<CornerCost<8>, 2, 4, 8, 4, 3, 4, 3, 1, 1, 2>(
          NewCornerCost<8>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                           acceleration_px_s2, dt_s, row_from_centre_px));
  }
  throw std::invalid_argument("CalibrateRig: num_dist must be 0, 4, 5 or 8");
}

struct PoseParams {
  double q[4] = {1, 0, 0, 0};  // w x y z
  double t[3] = {0, 0, 0};
  void Set(const Rigid3d& r) {
    Eigen::Quaterniond qq = r.rotation.normalized();
    if (qq.w() < 0) qq.coeffs() *= -1;
    q[0] = qq.w();
    q[1] = qq.x();
    q[2] = qq.y();
    q[3] = qq.z();
    for (int k = 0; k < 3; ++k) t[k] = r.translation[k];
  }
  Rigid3d Get() const {
    Eigen::Quaterniond qq(q[0], q[1], q[2], q[3]);
    qq.normalize();
    if (qq.w() < 0) qq.coeffs() *= -1;
    return Rigid3d(qq, Eigen::Vector3d(t[0], t[1], t[2]));
  }
};

struct CamParams {
  double intr[4] = {0, 0, 0, 0};
  double dist[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  double aspect = -1;  // > 0 when fy = aspect * fx is kept fixed
  PoseParams cam_from_world;
  double time_offset_s = 0;
  double line_time_s = 0;  // rolling shutter: time between two rows (estimate_rolling_shutter)
};

// The bundle adjustment's parameter blocks. The world is the solve frame (camera 0's frame) until
// the floor frame is applied. Ceres holds pointers into it: never copied while a problem lives.
struct SolveParams {
  std::vector<CamParams> cameras;
  std::map<int, PoseParams> world_from_board;  // frame -> board pose at that frame
  double board_warp_m[2] = {0, 0};  // paraboloid along the board's x and y (estimate_board_warp)
};

// The accepted views grouped by frame, the co-observations between cameras and the maximum
// spanning tree over them.
struct ViewGraph {
  std::map<int, std::vector<int>> frame_views;    // frame -> indices into the views
  std::vector<std::vector<int>> co_observations;  // [a][b]: frames both cameras saw the board
  std::vector<int> parent;  // the camera each joined the tree from (-1 for camera 0)
};

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  cv::cv2eigen(R, Re);
  return Rigid3d(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

// Per frame both cameras saw the board: b_from_a from their PnP poses.
std::vector<Rigid3d> PairCandidates(const std::vector<View>& views,
                                    const std::map<int, std::vector<int>>& frame_views, int a,
                                    int b) {
  std::vector<Rigid3d> candidates;
  for (const auto& [f, vs] : frame_views) {
    const View* va = nullptr;
    const View* vb = nullptr;
    for (int i : vs) {
      if (views[i].cam == a) va = &views[i];
      if (views[i].cam == b) vb = &views[i];
    }
    if (va && vb) candidates.push_back(vb->cam_from_board * va->cam_from_board.Inverse());
  }
  return candidates;
}

const IntrinsicsPrior* FindPrior(const std::vector<IntrinsicsPrior>& priors,
                                 const std::string& name) {
  for (const IntrinsicsPrior& p : priors)
    if (p.camera.name == name) return &p;
  return nullptr;
}

// Whether a camera's intrinsics stay constant in the bundle adjustment.
bool IntrinsicsFixed(const RigCalibrationOptions& options, const std::string& name) {
  if (!options.refine_intrinsics) return true;
  if (std::find(options.fixed_intrinsics.begin(), options.fixed_intrinsics.end(), name) !=
      options.fixed_intrinsics.end())
    return true;
  return options.fix_prior_intrinsics && FindPrior(options.intrinsics_priors, name) != nullptr;
}

// Residual (projected - observed, px) of corner k of view v under the current parameters.
Eigen::Vector2d CornerResidual(const Board& board, const Eigen::MatrixX3d& corners, const View& v,
                               size_t k, const CamParams& c, const PoseParams& world_from_board,
                               const double* board_warp_m, int nd) {
  CornerCost<8> cost(corners.row(v.ids[k]).transpose(), v.px[k], nd, c.aspect, v.velocity_px_s[k],
                     v.acceleration_px_s2[k], v.dt_s, v.px[k].y() - v.centre_row_px);
  cost.warp_basis = WarpBasis(board, cost.x_in_board);
  double r[2];
  cost(c.intr, c.dist, c.cam_from_world.q, c.cam_from_world.t, world_from_board.q,
       world_from_board.t, &c.time_offset_s, &c.line_time_s, board_warp_m, r);
  return Eigen::Vector2d(r[0], r[1]);
}

// Camera c of the solve with its name, image size and intrinsics, posed in the solve frame.
Camera CameraFromParams(const TakeDetections& detections, const CamParams& p, int c, int nd) {
  Camera cam;
  cam.name = detections.camera_names[c];
  cam.image_width = detections.image_widths[c];
  cam.image_height = detections.image_heights[c];
  cam.K = Eigen::Matrix3d::Identity();
  cam.K(0, 0) = p.intr[0];
  cam.K(1, 1) = p.aspect > 0 ? p.intr[0] * p.aspect : p.intr[1];
  cam.K(0, 2) = p.intr[2];
  cam.K(1, 2) = p.intr[3];
  cam.dist.assign(p.dist, p.dist + nd);
  cam.cam_from_world = p.cam_from_world.Get();
  return cam;
}

// Per camera, over its views in the solve: the median depth of the board centre (m) and the
// median tilt of the board against the optical axis (deg).
void MedianViewGeometry(const std::vector<View>& views, const SolveParams& params,
                        const Board& board, std::vector<double>* depth_m,
                        std::vector<double>* tilt_deg) {
  const int nc = static_cast<int>(params.cameras.size());
  std::vector<std::vector<double>> depth(nc), tilt(nc);
  const Eigen::Vector2d size = board.SizeM();
  const Eigen::Vector3d centre_in_board(size.x() / 2, size.y() / 2, 0);
  for (const View& v : views) {
    const Rigid3d cam_from_board =
        params.cameras[v.cam].cam_from_world.Get() * params.world_from_board.at(v.frame).Get();
    depth[v.cam].push_back((cam_from_board * centre_in_board).z());
    const double cos_tilt = std::abs((cam_from_board.rotation * Eigen::Vector3d::UnitZ()).z());
    tilt[v.cam].push_back(std::acos(std::min(1.0, cos_tilt)) * 180.0 / M_PI);
  }
  const auto median = [](std::vector<double> x) {
    if (x.empty()) return 0.0;
    std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
    return x[x.size() / 2];
  };
  depth_m->clear();
  tilt_deg->clear();
  for (int c = 0; c < nc; ++c) {
    depth_m->push_back(median(depth[c]));
    tilt_deg->push_back(median(tilt[c]));
  }
}

// Per camera the mean residual (projected - observed) of its inlier corners (error at most
// inlier_max_px) per cell of a grid over the image, and the count-weighted RMS of the cell means
// over the cells with at least kMinCellCorners corners: the systematic part of the residuals.
void FillResidualMaps(const Board& board, const std::vector<View>& views, const SolveParams& params,
                      const std::vector<std::vector<double>>& view_err, double inlier_max_px,
                      const TakeDetections& detections, int nd, RigCalibrationSummary* summary) {
  constexpr int kCols = 16, kMinCellCorners = 3;
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  for (size_t c = 0; c < params.cameras.size(); ++c) {
    CameraCalibrationStats& st = summary->cameras[c];
    st.residual_map_cols = kCols;
    st.residual_map_rows = std::max(
        1, static_cast<int>(std::lround(kCols * static_cast<double>(detections.image_heights[c]) /
                                        detections.image_widths[c])));
    st.residual_map_px.assign(static_cast<size_t>(kCols) * st.residual_map_rows,
                              Eigen::Vector2d::Zero());
    st.residual_map_count.assign(st.residual_map_px.size(), 0);
  }
  for (size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    CameraCalibrationStats& st = summary->cameras[v.cam];
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (view_err[i][k] > inlier_max_px) continue;
      const Eigen::Vector2d r =
          CornerResidual(board, corners, v, k, params.cameras[v.cam],
                         params.world_from_board.at(v.frame), params.board_warp_m, nd);
      const int col = std::clamp(static_cast<int>((v.px[k].x() + 0.5) * st.residual_map_cols /
                                                  detections.image_widths[v.cam]),
                                 0, st.residual_map_cols - 1);
      const int row = std::clamp(static_cast<int>((v.px[k].y() + 0.5) * st.residual_map_rows /
                                                  detections.image_heights[v.cam]),
                                 0, st.residual_map_rows - 1);
      const size_t cell = static_cast<size_t>(row) * st.residual_map_cols + col;
      st.residual_map_px[cell] += r;
      ++st.residual_map_count[cell];
    }
  }
  for (CameraCalibrationStats& st : summary->cameras) {
    double sq = 0;
    int n = 0;
    for (size_t cell = 0; cell < st.residual_map_px.size(); ++cell) {
      if (st.residual_map_count[cell] == 0) continue;
      st.residual_map_px[cell] /= st.residual_map_count[cell];
      if (st.residual_map_count[cell] < kMinCellCorners) continue;
      sq += st.residual_map_count[cell] * st.residual_map_px[cell].squaredNorm();
      n += st.residual_map_count[cell];
    }
    st.systematic_rms_px = n ? std::sqrt(sq / n) : 0;
  }
}

// Camera c's uncertainty from its covariances (unit residual variance, and clustered by frame).
CameraUncertainty CameraUncertaintyFromCovariances(const Camera& cam,
                                                   const Eigen::MatrixXd& covariance,
                                                   const Eigen::MatrixXd& robust_covariance,
                                                   double sigma2, double depth_m,
                                                   const RigCalibrationOptions& options) {
  const int nd = options.intrinsics.num_dist;
  const CameraUncertainty iid =
      DescribeCameraUncertainty(cam, sigma2 * covariance, depth_m, options.uncertainty);
  CameraUncertainty cu = iid;
  if (options.uncertainty.frame_clustered) {
    // The more cautious of the two: the clustered one is itself noisy with few frames.
    const CameraUncertainty clustered =
        DescribeCameraUncertainty(cam, robust_covariance, depth_m, options.uncertainty);
    if (clustered.fx_std_px >= iid.fx_std_px) cu = clustered;
  }
  cu.iid_focal_std_percent = iid.focal_std_percent;
  cu.iid_fx_std_px = iid.fx_std_px;
  cu.iid_rotation_std_deg = iid.rotation_std_deg;
  cu.iid_centre_std_mm = iid.centre_std_mm;
  cu.iid_covariance = iid.covariance;
  const IntrinsicsPrior* prior = FindPrior(options.intrinsics_priors, cam.name);
  if (cu.intrinsics_fixed && prior) {
    // Held fixed: how well they are known is what their own take said.
    const auto sd = [&](int k) { return std::sqrt(std::max(prior->covariance(k, k), 0.0)); };
    cu.fx_std_px = sd(0);
    cu.fy_std_px = sd(1);
    cu.cx_std_px = sd(2);
    cu.cy_std_px = sd(3);
    for (int k = 0; k < nd; ++k) cu.dist_std[k] = sd(4 + k);
    cu.focal_std_percent = 100 * std::max(cu.fx_std_px / cam.fx(), cu.fy_std_px / cam.fy());
    cu.intrinsics_std_source = prior->source;
  }
  return cu;
}

// The summary's uncertainty from the covariances of the final solve (unit residual variance),
// scaled by sigma^2, with each camera in the gauge (solve) frame.
void DescribeUncertainty(const Board& board, const std::vector<View>& views,
                         const SolveParams& params, const std::vector<Eigen::MatrixXd>& covariances,
                         const std::vector<Eigen::MatrixXd>& robust_covariances,
                         const TakeDetections& detections, const RigCalibrationOptions& options,
                         RigCalibrationSummary* summary) {
  std::vector<double> depth_m, tilt_deg;
  MedianViewGeometry(views, params, board, &depth_m, &tilt_deg);
  CalibrationUncertainty& u = summary->uncertainty;
  u.computed = true;
  u.message = "computed";
  u.gauge_camera = detections.camera_names[0];
  u.frame_clustered = options.uncertainty.frame_clustered;
  const double sigma2 = u.sigma_px * u.sigma_px;
  const int nd = options.intrinsics.num_dist;
  for (size_t c = 0; c < params.cameras.size(); ++c) {
    const Camera cam = CameraFromParams(detections, params.cameras[c], static_cast<int>(c), nd);
    CameraUncertainty cu = CameraUncertaintyFromCovariances(
        cam, covariances[c], robust_covariances[c], sigma2, depth_m[c], options);
    cu.median_tilt_deg = tilt_deg[c];
    cu.coverage = summary->cameras[c].coverage;
    u.cameras.push_back(std::move(cu));
  }
  u.warnings = UncertaintyWarnings(u, options.uncertainty);
}

std::string Fmt(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

// ---- Step: intrinsics -------------------------------------------------------------------------

// Counts camera c's rejected detections into *frames_rejected ("board not found" and "not
// processed" are no rejections) and returns "" or " (N detections rejected, mostly 'reason')".
// *inconsistent: some were rejected for inconsistent geometry.
std::string RejectionHint(const std::vector<BoardDetection>& per_camera, int* frames_rejected,
                          bool* inconsistent) {
  std::map<std::string, int> reasons;
  for (const BoardDetection& d : per_camera)
    if (!d.ok() && d.rejected != "board not found" && d.rejected != "not processed") {
      ++*frames_rejected;
      ++reasons[d.rejected.substr(0, d.rejected.find(" ("))];
    }
  *inconsistent = reasons.count("inconsistent geometry") > 0;
  if (reasons.empty()) return "";
  const auto top =
      std::max_element(reasons.begin(), reasons.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  return " (" + std::to_string(*frames_rejected) + " detections rejected, mostly '" + top->first +
         "')";
}

// False, with what to do in *error, when camera c has no or too few accepted board views.
bool CheckAcceptedViews(const TakeDetections& detections, const RigCalibrationOptions& options,
                        int c, CameraCalibrationStats* st, std::string* error) {
  const std::string& name = detections.camera_names[c];
  bool inconsistent = false;
  const std::string why =
      RejectionHint(detections.per_camera[c], &st->frames_rejected, &inconsistent);
  const int accepted = detections.NumAccepted(c);
  if (accepted == 0) {
    *error = "camera " + name + ": never sees the board" + why +
             (inconsistent ? "; does board.yaml match the printed board?"
                           : "; check its view, focus and exposure, and board.yaml");
    return false;
  }
  if (accepted < options.min_frames_per_camera) {
    *error = "camera " + name + ": only " + std::to_string(accepted) +
             " accepted board views (need " + std::to_string(options.min_frames_per_camera) + ")" +
             why + "; record more frames with the board in its view, and check board.yaml";
    return false;
  }
  return true;
}

std::string SizeText(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

// Camera c's starting intrinsics from its prior (an intrinsics take). False, with *error, when
// the prior's image size or distortion model differs from the take's.
bool IntrinsicsFromPrior(const TakeDetections& detections, const RigCalibrationOptions& options,
                         const IntrinsicsPrior& prior, int c, Camera* cam,
                         CameraCalibrationStats* st, std::string* error) {
  const std::string& name = detections.camera_names[c];
  const int nd = options.intrinsics.num_dist;
  if (prior.camera.image_width != detections.image_widths[c] ||
      prior.camera.image_height != detections.image_heights[c] ||
      static_cast<int>(prior.camera.dist.size()) != nd) {
    *error = "camera " + name + ": the intrinsics from " + prior.source + " are for " +
             SizeText(prior.camera.image_width, prior.camera.image_height) + " images with " +
             std::to_string(prior.camera.dist.size()) + " distortion coefficients, the take has " +
             SizeText(detections.image_widths[c], detections.image_heights[c]) + " and the model " +
             std::to_string(nd);
    return false;
  }
  *cam = prior.camera;
  cam->name = name;
  st->intrinsics_source = prior.source + (IntrinsicsFixed(options, name) ? ", fixed" : ", prior");
  return true;
}

// Camera c's starting intrinsics from `known` (options.initial_intrinsics), its distortion padded
// with zeros. False, with *error, when its image size differs or it has too many coefficients.
bool IntrinsicsFromGiven(const TakeDetections& detections, const RigCalibrationOptions& options,
                         const Camera& known, int c, Camera* cam, CameraCalibrationStats* st,
                         std::string* error) {
  const std::string& name = detections.camera_names[c];
  const int nd = options.intrinsics.num_dist;
  st->intrinsics_source = IntrinsicsFixed(options, name) ? "given, fixed" : "given, refined";
  if (known.image_width != detections.image_widths[c] ||
      known.image_height != detections.image_heights[c]) {
    *error = "camera " + name + ": the given intrinsics are for " +
             SizeText(known.image_width, known.image_height) + " images but the take has " +
             SizeText(detections.image_widths[c], detections.image_heights[c]);
    return false;
  }
  if (static_cast<int>(known.dist.size()) > nd) {
    *error = "camera " + name + ": the given intrinsics have " + std::to_string(known.dist.size()) +
             " distortion coefficients, more than the model's " + std::to_string(nd);
    return false;
  }
  cam->K = known.K;
  cam->dist = known.dist;
  cam->dist.resize(nd, 0.0);
  cam->image_width = known.image_width;
  cam->image_height = known.image_height;
  return true;
}

/// Step 1: every camera's starting intrinsics (`cams`, in the detections' order): from its prior,
/// else from the given intrinsics, else calibrateCamera on its views in this take. Fills each
/// camera's name, frames_rejected, intrinsics_source and intrinsics_rms_px. False, with one line
/// naming the camera in *error, when a camera has too few views or its intrinsics do not fit.
bool InitializeIntrinsics(const Board& board, const TakeDetections& detections,
                          const RigCalibrationOptions& options, std::vector<Camera>* cams,
                          RigCalibrationSummary* summary, std::string* error) {
  const int nc = static_cast<int>(detections.camera_names.size());
  cams->assign(nc, Camera());
  for (int c = 0; c < nc; ++c) {
    const std::string& name = detections.camera_names[c];
    CameraCalibrationStats& st = summary->cameras[c];
    st.name = name;
    (*cams)[c].name = name;
    if (!CheckAcceptedViews(detections, options, c, &st, error)) return false;
    if (const IntrinsicsPrior* prior = FindPrior(options.intrinsics_priors, name)) {
      if (!IntrinsicsFromPrior(detections, options, *prior, c, &(*cams)[c], &st, error))
        return false;
      continue;
    }
    const int known = options.initial_intrinsics.Find(name);
    if (known >= 0) {
      if (!IntrinsicsFromGiven(detections, options, options.initial_intrinsics.cameras[known], c,
                               &(*cams)[c], &st, error))
        return false;
      continue;
    }
    IntrinsicsSummary is;
    if (!CalibrateIntrinsics(board, detections.per_camera[c], detections.image_widths[c],
                             detections.image_heights[c], options.intrinsics, &(*cams)[c], &is,
                             error))
      return false;
    st.intrinsics_rms_px = is.rms_px;
    st.intrinsics_source = "calibrated from this take";
  }
  return true;
}

// ---- Step: per-view PnP -----------------------------------------------------------------------

// RMS reprojection error (px) of the inlier correspondences under the pose (rvec, tvec); 1e9
// when none is an inlier.
double PnPRms(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img,
              const std::vector<bool>& inlier, const cv::Mat& K, const cv::Mat& dist,
              const cv::Mat& rvec, const cv::Mat& tvec) {
  std::vector<cv::Point2d> proj;
  cv::projectPoints(obj, rvec, tvec, K, dist, proj);
  double sq = 0;
  int n = 0;
  for (size_t k = 0; k < proj.size(); ++k) {
    const double e = cv::norm(proj[k] - img[k]);
    if (!inlier[k]) continue;
    sq += e * e;
    ++n;
  }
  return n ? std::sqrt(sq / n) : 1e9;
}

// Pose of the board side from its corners: IPPE refined by Levenberg-Marquardt; when that leaves
// more than max_rms_px and there are at least 6 corners, RANSAC keeps the view and marks the bad
// corners in *inlier (the bundle adjustment's outlier rounds judge every corner again). False
// when OpenCV finds no pose.
bool SolveSidePose(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img,
                   const cv::Mat& K, const cv::Mat& dist, double max_rms_px, cv::Mat* rvec,
                   cv::Mat* tvec, std::vector<bool>* inlier, double* rms) {
  *rms = 1e9;
  try {
    if (!cv::solvePnP(obj, img, K, dist, *rvec, *tvec, false, cv::SOLVEPNP_IPPE)) return false;
    cv::solvePnPRefineLM(obj, img, K, dist, *rvec, *tvec);
    *rms = PnPRms(obj, img, *inlier, K, dist, *rvec, *tvec);
    if (*rms <= max_rms_px || obj.size() < 6) return true;
    std::vector<int> inl;
    cv::Mat r2, t2;
    if (cv::solvePnPRansac(obj, img, K, dist, r2, t2, false, 200, static_cast<float>(max_rms_px),
                           0.99, inl, cv::SOLVEPNP_IPPE) &&
        inl.size() >= std::max<size_t>(4, obj.size() * 7 / 10)) {
      std::fill(inlier->begin(), inlier->end(), false);
      std::vector<cv::Point3d> obj_in;
      std::vector<cv::Point2d> img_in;
      for (int k : inl) {
        (*inlier)[k] = true;
        obj_in.push_back(obj[k]);
        img_in.push_back(img[k]);
      }
      cv::solvePnPRefineLM(obj_in, img_in, K, dist, r2, t2);
      *rvec = r2;
      *tvec = t2;
      *rms = PnPRms(obj, img, *inlier, K, dist, *rvec, *tvec);
    }
    return true;
  } catch (const cv::Exception&) {
    return false;
  }
}

// One board view from a detection (at least 4 corners, one side of the board): its
// cam_from_board by PnP in the frame of the side it sees (z = 0 there). Nullopt when the corners
// do not span the plane, OpenCV finds no pose, the RMS exceeds max_pnp_rms_px, or the camera is
// not on the printed side of the pattern with the board in front of it. Throws
// std::invalid_argument on a corner id out of range or a detection that mixes both sides.
std::optional<View> ViewByPnP(const Board& board, const BoardDetection& d, const cv::Mat& K,
                              const cv::Mat& dist, const RigCalibrationOptions& options) {
  if (!CornersSpanPlane(board, d)) return std::nullopt;
  const Eigen::MatrixX3d corners_in_side = board.CornersInSide();
  const int num_corners = static_cast<int>(board.CornersInBoard().rows());
  const int per_side = board.NumCornersPerSide();
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  const int side = board.SideOfCorner(d.ids[0]);
  for (size_t k = 0; k < d.ids.size(); ++k) {
    if (d.ids[k] < 0 || d.ids[k] >= num_corners)
      throw std::invalid_argument("CalibrateRig: corner id out of range");
    if (board.SideOfCorner(d.ids[k]) != side)
      throw std::invalid_argument("CalibrateRig: a detection mixes both sides of the board");
    const int id = d.ids[k] % per_side;
    obj.emplace_back(corners_in_side(id, 0), corners_in_side(id, 1), 0.0);
    img.emplace_back(d.corners_px[k].x(), d.corners_px[k].y());
  }
  cv::Mat rvec, tvec;
  std::vector<bool> inlier(obj.size(), true);
  double rms = 1e9;
  if (!SolveSidePose(obj, img, K, dist, options.max_pnp_rms_px, &rvec, &tvec, &inlier, &rms))
    return std::nullopt;
  const Rigid3d cam_from_side = FromRvecTvec(rvec, tvec);
  const Eigen::Vector3d centre_in_side = cam_from_side.Inverse().translation;
  if (rms > options.max_pnp_rms_px || centre_in_side.z() >= 0 || tvec.at<double>(2) <= 0)
    return std::nullopt;
  View v;
  v.cam_from_board = cam_from_side * board.BoardFromSide(side).Inverse();
  v.ids = d.ids;
  v.px = d.corners_px;
  v.inlier = inlier;
  v.velocity_px_s.assign(v.ids.size(), Eigen::Vector2d::Zero());
  v.acceleration_px_s2.assign(v.ids.size(), Eigen::Vector2d::Zero());
  return v;
}

/// Step 2: every camera's board views by PnP with its starting intrinsics, camera by camera in
/// frame order; a rejected view counts in that camera's frames_rejected. False, with *error
/// naming the camera, when one keeps fewer than options.min_frames_per_camera.
bool SolveViewPoses(const Board& board, const TakeDetections& detections,
                    const RigCalibrationOptions& options, const std::vector<Camera>& cams,
                    std::vector<View>* views, RigCalibrationSummary* summary, std::string* error) {
  const int nc = static_cast<int>(cams.size());
  const int nd = options.intrinsics.num_dist;
  views->clear();
  for (int c = 0; c < nc; ++c) {
    cv::Mat K, dist;
    cv::eigen2cv(cams[c].K, K);
    dist = cv::Mat(1, nd, CV_64F);
    for (int k = 0; k < nd; ++k) dist.at<double>(0, k) = cams[c].dist[k];
    for (size_t f = 0; f < detections.per_camera[c].size(); ++f) {
      const BoardDetection& d = detections.per_camera[c][f];
      if (!d.ok() || d.ids.size() < 4) continue;
      std::optional<View> v = ViewByPnP(board, d, K, dist, options);
      if (!v) {
        ++summary->cameras[c].frames_rejected;
        continue;
      }
      v->cam = c;
      v->frame = static_cast<int>(f);
      v->centre_row_px = 0.5 * (detections.image_heights[c] - 1);
      views->push_back(std::move(*v));
    }
  }
  for (int c = 0; c < nc; ++c) {
    int n = 0;
    for (const View& v : *views) n += v.cam == c;
    if (n < options.min_frames_per_camera) {
      *error = "camera " + detections.camera_names[c] + ": only " + std::to_string(n) +
               " board views consistent with its intrinsics (need " +
               std::to_string(options.min_frames_per_camera) +
               "); does board.yaml match the printed board?";
      return false;
    }
  }
  return true;
}

// ---- Step: view graph and spanning tree -------------------------------------------------------

// Prim's maximum spanning tree over the co-observations from camera 0: graph->parent. An edge
// needs at least min_shared_frames frames. False, with *error naming the first unconnected
// camera, when some camera cannot join.
bool MaximumSpanningTree(const std::vector<std::string>& names, int min_shared_frames,
                         ViewGraph* graph, std::string* error) {
  const int nc = static_cast<int>(names.size());
  const std::vector<std::vector<int>>& count = graph->co_observations;
  graph->parent.assign(nc, -1);
  std::vector<bool> in_tree(nc, false);
  in_tree[0] = true;
  for (int step = 1; step < nc; ++step) {
    int best_a = -1, best_b = -1, best_w = 0;
    for (int a = 0; a < nc; ++a) {
      if (!in_tree[a]) continue;
      for (int b = 0; b < nc; ++b)
        if (!in_tree[b] && count[a][b] >= min_shared_frames && count[a][b] > best_w) {
          best_w = count[a][b];
          best_a = a;
          best_b = b;
        }
    }
    if (best_b < 0) {
      std::string missing;
      for (int b = 0; b < nc; ++b)
        if (!in_tree[b]) missing += (missing.empty() ? "" : ", ") + names[b];
      *error = "camera " + missing.substr(0, missing.find(',')) + ": shares no frames (at least " +
               std::to_string(min_shared_frames) +
               ") with the calibrated cameras (unconnected: " + missing +
               "); move the board where it and a neighbouring camera see it at the same time";
      return false;
    }
    in_tree[best_b] = true;
    graph->parent[best_b] = best_a;
  }
  return true;
}

/// Step 3: the views by frame, the co-observation counts and their maximum spanning tree; lists
/// every pair that shares a frame in summary->pairs. False, with *error, when the rig is not
/// connected.
bool BuildViewGraph(const std::vector<View>& views, const TakeDetections& detections,
                    const RigCalibrationOptions& options, ViewGraph* graph,
                    RigCalibrationSummary* summary, std::string* error) {
  const int nc = static_cast<int>(detections.camera_names.size());
  for (size_t i = 0; i < views.size(); ++i)
    graph->frame_views[views[i].frame].push_back(static_cast<int>(i));
  graph->co_observations.assign(nc, std::vector<int>(nc, 0));
  std::vector<std::vector<int>>& count = graph->co_observations;
  for (const auto& [f, vs] : graph->frame_views)
    for (size_t i = 0; i < vs.size(); ++i)
      for (size_t j = i + 1; j < vs.size(); ++j) {
        ++count[views[vs[i]].cam][views[vs[j]].cam];
        ++count[views[vs[j]].cam][views[vs[i]].cam];
      }
  if (!MaximumSpanningTree(detections.camera_names, options.min_shared_frames, graph, error))
    return false;
  for (int a = 0; a < nc; ++a)
    for (int b = a + 1; b < nc; ++b)
      if (count[a][b] > 0) {
        CameraPairStats pair;
        pair.a = a;
        pair.b = b;
        pair.co_observations = count[a][b];
        pair.in_spanning_tree = graph->parent[b] == a || graph->parent[a] == b;
        summary->pairs.push_back(pair);
      }
  return true;
}

// ---- Step: initial poses ----------------------------------------------------------------------

// Every camera's cam_from_world (world = camera 0) along the tree, in the order cameras joined
// it: each from its parent by the consensus of their per-frame relative poses.
std::vector<Rigid3d> InitialCamFromWorld(const std::vector<View>& views, const ViewGraph& graph) {
  const int nc = static_cast<int>(graph.parent.size());
  std::vector<Rigid3d> cam_from_world(nc);
  std::vector<bool> placed(nc, false);
  placed[0] = true;
  for (int round = 0; round < nc; ++round) {
    for (int b = 0; b < nc; ++b) {
      if (placed[b] || !placed[graph.parent[b]]) continue;
      const int a = graph.parent[b];
      const RelativePoseConsensus rel =
          RelativePoseByConsensus(PairCandidates(views, graph.frame_views, a, b));
      cam_from_world[b] = rel.b_from_a * cam_from_world[a];
      placed[b] = true;
    }
  }
  return cam_from_world;
}

// Every camera's cam_from_world (world = the first camera) from the starting rig `given`, matched
// by name. False, with *error naming the camera, when one is not in it.
bool GivenCamFromWorld(const Rig& given, const std::vector<std::string>& names,
                       std::vector<Rigid3d>* cam_from_world, std::string* error) {
  cam_from_world->clear();
  for (const std::string& name : names) {
    const int g = given.Find(name);
    if (g < 0) {
      *error =
          "camera " + name + ": not in the starting rig (its cameras must carry the take's names)";
      return false;
    }
    cam_from_world->push_back(given.cameras[g].cam_from_world);
  }
  const Rigid3d first_from_world = (*cam_from_world)[0];
  for (Rigid3d& p : *cam_from_world) p = p * first_from_world.Inverse();
  return true;
}

/// Step 4: the solve's starting parameters: each camera's intrinsics and cam_from_world (from
/// options.initial_poses, else along the spanning tree), and each frame's world_from_board from
/// the view with the most corners. False, with *error, when a camera is not in initial_poses.
bool InitialParams(const std::vector<View>& views, const ViewGraph& graph,
                   const TakeDetections& detections, const std::vector<Camera>& cams,
                   const RigCalibrationOptions& options, SolveParams* params,
                   RigCalibrationSummary* summary, std::string* error) {
  const int nc = static_cast<int>(cams.size());
  const int nd = options.intrinsics.num_dist;
  std::vector<Rigid3d> cam_from_world;
  if (options.initial_poses.cameras.empty()) {
    cam_from_world = InitialCamFromWorld(views, graph);
    summary->initial_poses_source = "spanning tree";
  } else {
    if (!GivenCamFromWorld(options.initial_poses, detections.camera_names, &cam_from_world, error))
      return false;
    summary->initial_poses_source = "given rig";
  }
  for (const auto& [f, vs] : graph.frame_views) {
    int best = vs[0];
    for (int i : vs)
      if (views[i].ids.size() > views[best].ids.size()) best = i;
    params->world_from_board[f].Set(cam_from_world[views[best].cam].Inverse() *
                                    views[best].cam_from_board);
  }
  params->cameras.assign(nc, CamParams());
  for (int c = 0; c < nc; ++c) {
    CamParams& p = params->cameras[c];
    p.intr[0] = cams[c].fx();
    p.intr[1] = cams[c].fy();
    p.intr[2] = cams[c].cx();
    p.intr[3] = cams[c].cy();
    for (int k = 0; k < nd; ++k) p.dist[k] = cams[c].dist[k];
    if (options.intrinsics.fix_aspect_ratio) p.aspect = cams[c].fy() / cams[c].fx();
    p.cam_from_world.Set(cam_from_world[c]);
  }
  return true;
}

// ---- Step: image velocities (time offsets) ----------------------------------------------------

// Sets v's dt_s (the frameset's mean capture time minus this camera's) and each corner's image
// velocity and acceleration from the same camera's nearest processed frames before and after,
// within max_velocity_gap_s: the parabola through the three samples, or the one-sided slope.
void ViewImageVelocities(const TakeDetections& detections, const RigCalibrationOptions& options,
                         View* view) {
  View& v = *view;
  const int nc = static_cast<int>(detections.camera_names.size());
  const auto t_s = [&](int c, int f) { return 1e-9 * detections.timestamps_ns[c][f]; };
  double ref = 0;
  for (int c = 0; c < nc; ++c) ref += t_s(c, v.frame);
  v.dt_s = ref / nc - t_s(v.cam, v.frame);
  // The nearest processed frame before (step -1) or after (+1) the view, within the gap (with
  // --frame-step the neighbours are frame_step apart); -1 if none.
  const auto neighbour = [&](int step) {
    for (int g = v.frame + step; g >= 0 && g < detections.num_frames; g += step) {
      if (std::abs(t_s(v.cam, g) - t_s(v.cam, v.frame)) > options.max_velocity_gap_s) break;
      if (detections.per_camera[v.cam][g].rejected != "not processed") return g;
    }
    return -1;
  };
  // Position of corner `id` at frame g, when seen there.
  const auto seen_at = [&](int g, int id, Eigen::Vector2d* x) {
    if (g < 0) return false;
    const BoardDetection& d = detections.per_camera[v.cam][g];
    if (!d.ok()) return false;
    const auto it = std::lower_bound(d.ids.begin(), d.ids.end(), id);
    if (it == d.ids.end() || *it != id) return false;
    *x = d.corners_px[it - d.ids.begin()];
    return true;
  };
  const int fb = neighbour(-1), fa = neighbour(+1);
  const double t = t_s(v.cam, v.frame);
  for (size_t k = 0; k < v.ids.size(); ++k) {
    Eigen::Vector2d before = Eigen::Vector2d::Zero(), after = Eigen::Vector2d::Zero();
    const bool b = seen_at(fb, v.ids[k], &before);
    const bool a = seen_at(fa, v.ids[k], &after);
    Eigen::Vector2d vel = Eigen::Vector2d::Zero(), acc = Eigen::Vector2d::Zero();
    if (a && b) {
      // The parabola through the three samples (unequal spacing): its slope and curvature at
      // the view's own time.
      const double h0 = t - t_s(v.cam, fb), h1 = t_s(v.cam, fa) - t;
      const Eigen::Vector2d s0 = (v.px[k] - before) / h0, s1 = (after - v.px[k]) / h1;
      vel = (h1 * s0 + h0 * s1) / (h0 + h1);
      acc = 2.0 * (s1 - s0) / (h0 + h1);
    } else if (a) {
      vel = (after - v.px[k]) / (t_s(v.cam, fa) - t);
    } else if (b) {
      vel = (v.px[k] - before) / (t - t_s(v.cam, fb));
    }
    if (vel.allFinite() && acc.allFinite()) {
      v.velocity_px_s[k] = vel;
      v.acceleration_px_s2[k] = acc;
    }
  }
}

/// Step 5 (estimate_time_offsets): every view's image velocities and time shift. False, with
/// *error, when the detections lack a capture timestamp for a camera or a frame.
bool EstimateImageVelocities(const TakeDetections& detections, const RigCalibrationOptions& options,
                             std::vector<View>* views, std::string* error) {
  const int nc = static_cast<int>(detections.camera_names.size());
  if (detections.timestamps_ns.size() != static_cast<size_t>(nc)) {
    *error = "time offsets: the detections carry no capture timestamps (re-run detection)";
    return false;
  }
  for (int c = 0; c < nc; ++c)
    if (static_cast<int64_t>(detections.timestamps_ns[c].size()) != detections.num_frames) {
      *error = "camera " + detections.camera_names[c] +
               ": time offsets need a capture timestamp for every frame";
      return false;
    }
  for (View& v : *views) ViewImageVelocities(detections, options, &v);
  return true;
}

// ---- Step: bundle adjustment ------------------------------------------------------------------

// What a Ceres problem of one round refers to but does not own.
struct ProblemParts {
  explicit ProblemParts(double loss_scale_px) : loss(loss_scale_px) {}
  ceres::HuberLoss loss;
  ceres::QuaternionManifold quat;
  std::vector<std::unique_ptr<ceres::Manifold>> subsets;
};

// One residual per inlier corner of every view.
void AddCornerResiduals(const Board& board, const std::vector<View>& views, int nd,
                        ProblemParts* parts, SolveParams* params, ceres::Problem* problem) {
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  for (const View& v : views) {
    CamParams& c = params->cameras[v.cam];
    PoseParams& b = params->world_from_board[v.frame];
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (!v.inlier[k]) continue;
      const Eigen::Vector3d x = corners.row(v.ids[k]).transpose();
      problem->AddResidualBlock(
          MakeCost(nd, x, WarpBasis(board, x), v.px[k], c.aspect, v.velocity_px_s[k],
                   v.acceleration_px_s2[k], v.dt_s, v.px[k].y() - v.centre_row_px),
          &parts->loss, c.intr, c.dist, c.cam_from_world.q, c.cam_from_world.t, b.q, b.t,
          &c.time_offset_s, &c.line_time_s, params->board_warp_m);
    }
  }
}

// Per camera: the rotation manifold, and its intrinsics fixed, pulled to their prior, or free
// with the constant parts of the model (aspect, principal point, tangential distortion).
void ConfigureIntrinsicsBlocks(const TakeDetections& detections,
                               const RigCalibrationOptions& options, ProblemParts* parts,
                               SolveParams* params, ceres::Problem* problem) {
  const int nd = options.intrinsics.num_dist;
  const int dist_block = std::max(nd, 1);
  for (size_t c = 0; c < params->cameras.size(); ++c) {
    CamParams& p = params->cameras[c];
    if (!problem->HasParameterBlock(p.intr)) continue;
    problem->SetManifold(p.cam_from_world.q, &parts->quat);
    const IntrinsicsPrior* prior = FindPrior(options.intrinsics_priors, detections.camera_names[c]);
    const bool fixed = IntrinsicsFixed(options, detections.camera_names[c]);
    if (prior && !fixed)
      problem->AddResidualBlock(MakeIntrinsicsPriorCost(*prior, nd), nullptr, p.intr, p.dist);
    if (fixed) {
      problem->SetParameterBlockConstant(p.intr);
      problem->SetParameterBlockConstant(p.dist);
      continue;
    }
    std::vector<int> const_intr;
    if (options.intrinsics.fix_aspect_ratio) const_intr.push_back(1);
    if (options.intrinsics.fix_principal_point) {
      const_intr.push_back(2);
      const_intr.push_back(3);
    }
    if (!const_intr.empty()) {
      parts->subsets.push_back(std::make_unique<ceres::SubsetManifold>(4, const_intr));
      problem->SetManifold(p.intr, parts->subsets.back().get());
    }
    if (nd == 0) {
      problem->SetParameterBlockConstant(p.dist);
    } else if (options.intrinsics.zero_tangential) {
      parts->subsets.push_back(
          std::make_unique<ceres::SubsetManifold>(dist_block, std::vector<int>{2, 3}));
      problem->SetManifold(p.dist, parts->subsets.back().get());
    }
  }
}

// Gauge: camera 0 is the world frame during the solve; the board fixes the scale. A common time
// offset of all cameras is absorbed by the board poses, so camera 0's stays 0; the others are
// bounded (or constant without the time model). Every camera's line time is bounded by
// max_readout_s over its rows (constant unless estimate_rolling_shutter). Board rotations on
// their manifold; the warp constant unless estimated.
void ConfigureGaugeAndGlobals(const TakeDetections& detections,
                              const RigCalibrationOptions& options, ProblemParts* parts,
                              SolveParams* params, ceres::Problem* problem) {
  std::vector<CamParams>& cp = params->cameras;
  problem->SetParameterBlockConstant(cp[0].cam_from_world.q);
  problem->SetParameterBlockConstant(cp[0].cam_from_world.t);
  for (size_t c = 0; c < cp.size(); ++c) {
    if (!problem->HasParameterBlock(&cp[c].time_offset_s)) continue;
    if (!options.estimate_time_offsets || c == 0) {
      problem->SetParameterBlockConstant(&cp[c].time_offset_s);
    } else {
      problem->SetParameterLowerBound(&cp[c].time_offset_s, 0, -options.max_time_offset_s);
      problem->SetParameterUpperBound(&cp[c].time_offset_s, 0, options.max_time_offset_s);
    }
  }
  for (size_t c = 0; c < cp.size(); ++c) {
    if (!problem->HasParameterBlock(&cp[c].line_time_s)) continue;
    if (!options.estimate_rolling_shutter) {
      problem->SetParameterBlockConstant(&cp[c].line_time_s);
      continue;
    }
    const double max_line_time_s = options.max_readout_s / detections.image_heights[c];
    problem->SetParameterLowerBound(&cp[c].line_time_s, 0, -max_line_time_s);
    problem->SetParameterUpperBound(&cp[c].line_time_s, 0, max_line_time_s);
  }
  for (auto& [f, b] : params->world_from_board)
    if (problem->HasParameterBlock(b.q)) problem->SetManifold(b.q, &parts->quat);
  if (!options.estimate_board_warp && problem->HasParameterBlock(params->board_warp_m))
    problem->SetParameterBlockConstant(params->board_warp_m);
}

ceres::Solver::Options BundleSolverOptions(const RigCalibrationOptions& options) {
  ceres::Solver::Options sopt;
  sopt.linear_solver_type = ceres::DENSE_SCHUR;
  sopt.num_threads = options.num_threads;
  sopt.max_num_iterations = options.max_iterations;
  sopt.function_tolerance = 1e-10;
  sopt.gradient_tolerance = 1e-12;
  sopt.parameter_tolerance = 1e-10;
  return sopt;
}

// Every corner's reprojection error (px; inliers and earlier outliers), per view in corner order,
// and the robust sigma of the inliers' errors (their median over that of a 2-D Gaussian norm).
double CornerErrors(const Board& board, const std::vector<View>& views, const SolveParams& params,
                    int nd, std::vector<std::vector<double>>* view_err) {
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  std::vector<double> errs;
  view_err->assign(views.size(), {});
  for (size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    for (size_t k = 0; k < v.ids.size(); ++k) {
      const Eigen::Vector2d r =
          CornerResidual(board, corners, v, k, params.cameras[v.cam],
                         params.world_from_board.at(v.frame), params.board_warp_m, nd);
      const double e = std::hypot(r[0], r[1]);
      (*view_err)[i].push_back(e);
      if (v.inlier[k]) errs.push_back(e);
    }
  }
  std::nth_element(errs.begin(), errs.begin() + errs.size() / 2, errs.end());
  return errs[errs.size() / 2] / 1.1774;  // median of a 2-D Gaussian norm
}

// Marks each corner an inlier when its error is at most inlier_max_px; returns how many changed.
int UpdateInliers(const std::vector<std::vector<double>>& view_err, double inlier_max_px,
                  std::vector<View>* views) {
  int changed = 0;
  for (size_t i = 0; i < views->size(); ++i)
    for (size_t k = 0; k < (*views)[i].ids.size(); ++k) {
      const bool in = view_err[i][k] <= inlier_max_px;
      if (in != (*views)[i].inlier[k]) ++changed;
      (*views)[i].inlier[k] = in;
    }
  return changed;
}

// Per camera over the inliers of the final solve: RMS, corners used and dropped, frames used,
// coverage and time offset; the overall RMS. Returns the sum of squared inlier errors.
double FillCameraStats(const std::vector<View>& views,
                       const std::vector<std::vector<double>>& view_err, double inlier_max_px,
                       const SolveParams& params, const TakeDetections& detections,
                       RigCalibrationSummary* summary) {
  const int nc = static_cast<int>(params.cameras.size());
  std::vector<double> sq(nc, 0);
  std::vector<std::vector<BoardDetection>> used(nc);
  for (size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    CameraCalibrationStats& st = summary->cameras[v.cam];
    BoardDetection d;
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (view_err[i][k] > inlier_max_px) {
        ++st.outliers;
        continue;
      }
      sq[v.cam] += view_err[i][k] * view_err[i][k];
      ++st.observations;
      d.ids.push_back(v.ids[k]);
      d.corners_px.push_back(v.px[k]);
    }
    ++st.frames_used;
    used[v.cam].push_back(d);
  }
  double total = 0;
  int total_n = 0;
  for (int c = 0; c < nc; ++c) {
    CameraCalibrationStats& st = summary->cameras[c];
    st.rms_px = st.observations ? std::sqrt(sq[c] / st.observations) : 0;
    st.coverage = ImageCoverage(used[c], detections.image_widths[c], detections.image_heights[c]);
    total += sq[c];
    total_n += st.observations;
  }
  summary->rms_px = total_n ? std::sqrt(total / total_n) : 0;
  return total;
}

// Per pair: the RMS of both cameras' inlier corners at the frames they share, the solved relative
// pose, and how the per-frame candidates spread around it.
void FillPairStats(const std::vector<View>& views, const ViewGraph& graph,
                   const std::vector<std::vector<double>>& view_err, double inlier_max_px,
                   const SolveParams& params, RigCalibrationSummary* summary) {
  for (CameraPairStats& pair : summary->pairs) {
    double pair_sq = 0;
    int pair_n = 0;
    for (const auto& [f, vs] : graph.frame_views) {
      int ia = -1, ib = -1;
      for (int i : vs) {
        if (views[i].cam == pair.a) ia = i;
        if (views[i].cam == pair.b) ib = i;
      }
      if (ia < 0 || ib < 0) continue;
      for (int i : {ia, ib})
        for (double e : view_err[i])
          if (e <= inlier_max_px) {
            pair_sq += e * e;
            ++pair_n;
          }
    }
    pair.rms_px = pair_n ? std::sqrt(pair_sq / pair_n) : 0;
    const Rigid3d b_from_a = params.cameras[pair.b].cam_from_world.Get() *
                             params.cameras[pair.a].cam_from_world.Get().Inverse();
    pair.rotation_deg = RotationDifferenceDeg(b_from_a, Rigid3d());
    pair.baseline_m = b_from_a.translation.norm();
    pair.candidates =
        SpreadAround(b_from_a, PairCandidates(views, graph.frame_views, pair.a, pair.b));
  }
}

// The covariances of the final solve's camera parameters (unit residual variance, and clustered
// by frame), with the board poses eliminated; sigma from the inliers' squared errors
// `inlier_sq_px2` over the degrees of freedom, and the standard deviations of the board warp and
// (estimate_rolling_shutter) of each camera's readout time (the line times' blocks). On a
// failure the covariances stay empty and the uncertainty's message says why.
void ComputeCovariances(const ceres::Solver::Summary& ceres_summary, double inlier_sq_px2,
                        const TakeDetections& detections, const RigCalibrationOptions& options,
                        ceres::Problem* problem, SolveParams* params,
                        std::vector<Eigen::MatrixXd>* covariances,
                        std::vector<Eigen::MatrixXd>* robust_covariances,
                        RigCalibrationSummary* summary) {
  const int nd = options.intrinsics.num_dist;
  CovarianceBlocks blocks;
  for (CamParams& p : params->cameras)
    blocks.cameras.push_back(
        {p.intr, p.dist, p.cam_from_world.q, p.cam_from_world.t, &p.time_offset_s, nd, p.aspect});
  blocks.global.push_back(params->board_warp_m);
  for (CamParams& p : params->cameras) blocks.global.push_back(&p.line_time_s);
  for (auto& [f, b] : params->world_from_board) blocks.local.push_back({b.q, b.t});
  std::string why;
  std::vector<Eigen::MatrixXd> global;
  if (!ComputeCameraCovariances(problem, blocks, options.num_threads, covariances, &global,
                                robust_covariances, options.uncertainty.cluster_correction, &why)) {
    covariances->clear();
    summary->uncertainty.message = why;
    return;
  }
  // Ceres' num_effective_parameters counts constant blocks too; the line times held constant
  // (rolling shutter off) are left out of it, so that the figures are those of the model
  // without them.
  const int constant_line_times =
      options.estimate_rolling_shutter ? 0 : static_cast<int>(params->cameras.size());
  const int parameters = ceres_summary.num_effective_parameters - constant_line_times;
  const int dof = ceres_summary.num_residuals - parameters;
  summary->uncertainty.residuals = ceres_summary.num_residuals;
  summary->uncertainty.free_parameters = parameters;
  summary->uncertainty.sigma_px = dof > 0 ? std::sqrt(inlier_sq_px2 / dof) : 0;
  summary->board_warp_std_m =
      summary->uncertainty.sigma_px * global[0].diagonal().cwiseMax(0).cwiseSqrt();
  if (!options.estimate_rolling_shutter) return;
  for (size_t c = 0; c < params->cameras.size(); ++c)
    summary->cameras[c].readout_std_ms = 1e3 * summary->uncertainty.sigma_px *
                                         std::sqrt(std::max(global[1 + c](0, 0), 0.0)) *
                                         detections.image_heights[c];
}

// The statistics of the final solve of the bundle adjustment, while its problem still lives.
void DescribeFinalSolve(const Board& board, const TakeDetections& detections,
                        const RigCalibrationOptions& options, const std::vector<View>& views,
                        const ViewGraph& graph, const std::vector<std::vector<double>>& view_err,
                        double inlier_max_px, const ceres::Solver::Summary& ceres_summary,
                        ceres::Problem* problem, SolveParams* params,
                        std::vector<Eigen::MatrixXd>* covariances,
                        std::vector<Eigen::MatrixXd>* robust_covariances,
                        RigCalibrationSummary* summary) {
  const int nd = options.intrinsics.num_dist;
  const double inlier_sq_px2 =
      FillCameraStats(views, view_err, inlier_max_px, *params, detections, summary);
  summary->time_offsets_estimated = options.estimate_time_offsets;
  summary->rolling_shutter_estimated = options.estimate_rolling_shutter;
  for (size_t c = 0; c < params->cameras.size(); ++c) {
    summary->cameras[c].time_offset_ms = 1e3 * params->cameras[c].time_offset_s;
    summary->cameras[c].readout_ms =
        1e3 * params->cameras[c].line_time_s * detections.image_heights[c];
  }
  FillPairStats(views, graph, view_err, inlier_max_px, *params, summary);
  FillResidualMaps(board, views, *params, view_err, inlier_max_px, detections, nd, summary);
  if (options.estimate_board_warp) {
    summary->board_warp_estimated = true;
    summary->board_warp_m = Eigen::Vector2d(params->board_warp_m[0], params->board_warp_m[1]);
  }
  if (options.uncertainty.enabled)
    ComputeCovariances(ceres_summary, inlier_sq_px2, detections, options, problem, params,
                       covariances, robust_covariances, summary);
}

RigCalibrationTermination TerminationOf(const ceres::Solver::Summary& s) {
  if (s.termination_type == ceres::CONVERGENCE) return RigCalibrationTermination::kConverged;
  if (s.termination_type == ceres::NO_CONVERGENCE)
    return RigCalibrationTermination::kIterationLimit;
  return RigCalibrationTermination::kSolverEnded;
}

/// Step 6: the bundle adjustment of every camera, board pose, time offset and the board warp
/// (Huber loss), re-solved after dropping outlier corners (above max(outlier_min_px,
/// outlier_sigmas * robust sigma)) until none changes or outlier_rounds are done. Fills the
/// summary's statistics, costs and termination and, when enabled, the camera covariances (empty
/// on a failure of the covariance). False, with *error, when Ceres gives no usable solution.
bool BundleAdjust(const Board& board, const TakeDetections& detections,
                  const RigCalibrationOptions& options, const ViewGraph& graph,
                  std::vector<View>* views, SolveParams* params,
                  std::vector<Eigen::MatrixXd>* covariances,
                  std::vector<Eigen::MatrixXd>* robust_covariances, RigCalibrationSummary* summary,
                  std::string* error) {
  const int nd = options.intrinsics.num_dist;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solver::Summary ceres_summary;
  for (int round = 0; round <= options.outlier_rounds; ++round) {
    ProblemParts parts(options.loss_scale_px);
    ceres::Problem::Options popt;
    popt.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popt);
    AddCornerResiduals(board, *views, nd, &parts, params, &problem);
    ConfigureIntrinsicsBlocks(detections, options, &parts, params, &problem);
    ConfigureGaugeAndGlobals(detections, options, &parts, params, &problem);
    ceres::Solve(BundleSolverOptions(options), &problem, &ceres_summary);
    if (round == 0) summary->initial_cost = ceres_summary.initial_cost;
    summary->iterations += static_cast<int>(ceres_summary.iterations.size());
    if (!ceres_summary.IsSolutionUsable()) {
      *error = "bundle adjustment failed: " + ceres_summary.message;
      return false;
    }
    std::vector<std::vector<double>> view_err;
    const double sigma = CornerErrors(board, *views, *params, nd, &view_err);
    const double inlier_max_px = std::max(options.outlier_min_px, options.outlier_sigmas * sigma);
    const int changed = UpdateInliers(view_err, inlier_max_px, views);
    if (changed == 0 || round == options.outlier_rounds) {
      DescribeFinalSolve(board, detections, options, *views, graph, view_err, inlier_max_px,
                         ceres_summary, &problem, params, covariances, robust_covariances, summary);
      break;
    }
  }
  summary->solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  summary->final_cost = ceres_summary.final_cost;
  summary->num_residuals = ceres_summary.num_residuals;
  summary->ceres_brief_report = ceres_summary.BriefReport();
  summary->termination = TerminationOf(ceres_summary);
  summary->message = ceres_summary.message;
  return true;
}

// ---- Step: floor frame ------------------------------------------------------------------------

/// Step 7: the world frame. new_from_old maps the solve frame (camera 0) to the world: identity
/// without a floor frame, else the board at options.floor_frame lying printed side up (world z =
/// -board z, world x = board x). False, with *error, when no camera saw the board at that frame.
bool WorldFromSolveFrame(const RigCalibrationOptions& options, const SolveParams& params,
                         Rigid3d* new_from_old, std::string* error) {
  *new_from_old = Rigid3d();
  if (options.floor_frame < 0) return true;
  const auto it = params.world_from_board.find(options.floor_frame);
  if (it == params.world_from_board.end()) {
    *error = "floor frame " + std::to_string(options.floor_frame) +
             ": no camera saw the board at that frame; pick a frame where the board lies on the "
             "floor in view of a camera";
    return false;
  }
  const Rigid3d old_from_board = it->second.Get();
  const Rigid3d world_from_board(Eigen::Quaterniond(0, 1, 0, 0), Eigen::Vector3d::Zero());
  *new_from_old = world_from_board * old_from_board.Inverse();
  return true;
}

// The calibrated rig and the board poses in the world frame.
void WriteRigAndBoardPoses(const TakeDetections& detections, const SolveParams& params, int nd,
                           const Rigid3d& new_from_old, Rig* rig, RigCalibrationSummary* summary) {
  rig->cameras.clear();
  for (size_t c = 0; c < params.cameras.size(); ++c) {
    Camera cam = CameraFromParams(detections, params.cameras[c], static_cast<int>(c), nd);
    cam.cam_from_world = cam.cam_from_world * new_from_old.Inverse();
    rig->cameras.push_back(cam);
  }
  for (const auto& [f, b] : params.world_from_board) {
    summary->board_frames.push_back(f);
    summary->world_from_board.push_back(new_from_old * b.Get());
  }
}

// The camera with the highest RMS (ties: the first of them).
int WeakestCamera(const std::vector<CameraCalibrationStats>& cameras) {
  int weakest = 0;
  for (size_t c = 1; c < cameras.size(); ++c)
    if (cameras[c].rms_px > cameras[weakest].rms_px) weakest = static_cast<int>(c);
  return weakest;
}

// Throws std::invalid_argument unless there are cameras and every per-camera list has one entry
// per camera.
void CheckDetections(const TakeDetections& detections) {
  const size_t nc = detections.camera_names.size();
  if (nc == 0) throw std::invalid_argument("CalibrateRig: no cameras");
  if (detections.per_camera.size() != nc || detections.image_widths.size() != nc ||
      detections.image_heights.size() != nc)
    throw std::invalid_argument("CalibrateRig: detections have inconsistent sizes");
}

}  // namespace

const char* TerminationName(RigCalibrationTermination t) {
  switch (t) {
    case RigCalibrationTermination::kNotRun:
      return "not run";
    case RigCalibrationTermination::kConverged:
      return "converged";
    case RigCalibrationTermination::kIterationLimit:
      return "iteration limit";
    case RigCalibrationTermination::kSolverEnded:
      return "solver ended";
    case RigCalibrationTermination::kFailed:
      return "failed";
  }
  return "unknown";
}

void RigCalibrationOptions::Check() const {
  intrinsics.Check();
  uncertainty.Check();
  if (!(loss_scale_px > 0))
    throw std::invalid_argument("RigCalibrationOptions: loss_scale_px must be > 0");
  if (!(outlier_min_px > 0) || !(outlier_sigmas > 0) || outlier_rounds < 0)
    throw std::invalid_argument("RigCalibrationOptions: bad outlier settings");
  if (!(max_pnp_rms_px > 0))
    throw std::invalid_argument("RigCalibrationOptions: max_pnp_rms_px must be > 0");
  if (min_frames_per_camera < 1 || min_shared_frames < 1)
    throw std::invalid_argument("RigCalibrationOptions: frame minimums must be >= 1");
  if (floor_frame < -1)
    throw std::invalid_argument("RigCalibrationOptions: floor_frame must be >= -1");
  if (!(max_time_offset_s > 0) || !(max_velocity_gap_s > 0))
    throw std::invalid_argument(
        "RigCalibrationOptions: max_time_offset_s and max_velocity_gap_s must be > 0");
  if (max_iterations < 1 || num_threads < 1)
    throw std::invalid_argument(
        "RigCalibrationOptions: max_iterations and num_threads must be >= 1");
  if (estimate_rolling_shutter && !estimate_time_offsets)
    throw std::invalid_argument(
        "RigCalibrationOptions: estimate_rolling_shutter needs estimate_time_offsets");
  if (!(max_readout_s > 0))
    throw std::invalid_argument("RigCalibrationOptions: max_readout_s must be > 0");
}

std::string RigCalibrationSummary::TerminationText() const {
  switch (termination) {
    case RigCalibrationTermination::kConverged:
      return "converged";
    case RigCalibrationTermination::kIterationLimit:
      return "stopped at the iteration limit";
    case RigCalibrationTermination::kSolverEnded:
      return "ended (" + message + ")";
    case RigCalibrationTermination::kNotRun:
    case RigCalibrationTermination::kFailed:
      return message;
  }
  return message;
}

std::string RigCalibrationSummary::BriefReport() const {
  std::ostringstream os;
  if (!success) {
    os << "Rig calibration failed: " << TerminationText();
    return os.str();
  }
  int obs = 0;
  for (const CameraCalibrationStats& c : cameras) obs += c.observations;
  os << "Rig calibration " << TerminationText() << " after " << iterations << " iterations (cost "
     << Fmt("%.4g", initial_cost) << " -> " << Fmt("%.4g", final_cost) << "): " << cameras.size()
     << " cameras, " << board_frames.size() << " board poses, " << obs << " corners, RMS "
     << Fmt("%.3f", rms_px) << " px (";
  for (size_t c = 0; c < cameras.size(); ++c)
    os << (c ? ", " : "") << cameras[c].name << " " << Fmt("%.3f", cameras[c].rms_px);
  os << ").";
  if (time_offsets_estimated) {
    os << " Time offsets (ms, from " << cameras[0].name << "):";
    for (size_t c = 1; c < cameras.size(); ++c)
      os << (c > 1 ? "," : "") << " " << cameras[c].name << " "
         << Fmt("%+.1f", cameras[c].time_offset_ms);
    os << ".";
  }
  if (rolling_shutter_estimated) {
    os << " Readout times (ms, top to bottom row):";
    for (size_t c = 0; c < cameras.size(); ++c)
      os << (c ? "," : "") << " " << cameras[c].name << " " << Fmt("%+.1f", cameras[c].readout_ms);
    os << ".";
  }
  if (weakest_camera >= 0) {
    const CameraCalibrationStats& w = cameras[weakest_camera];
    os << " Weakest camera: " << w.name << " (RMS " << Fmt("%.3f", w.rms_px) << " px, "
       << w.frames_used << " frames used, " << w.frames_rejected << " rejected, " << w.outliers
       << " outlier corners, coverage " << Fmt("%.0f", 100 * w.coverage) << "%).";
  }
  return os.str();
}

bool CalibrateRig(const Board& board, const TakeDetections& detections,
                  const RigCalibrationOptions& options, Rig* rig, RigCalibrationSummary* summary,
                  std::string* error) {
  options.Check();
  board.Check();
  CheckDetections(detections);
  *summary = RigCalibrationSummary();
  const auto fail = [&]() {
    summary->termination = RigCalibrationTermination::kFailed;
    summary->message = *error;
    return false;
  };
  if (options.floor_frame >= detections.num_frames) {
    *error = "floor frame " + std::to_string(options.floor_frame) +
             " is past the take's last frame (" + std::to_string(detections.num_frames) +
             " frames: 0.." + std::to_string(detections.num_frames - 1) + ")";
    return fail();
  }
  summary->cameras.resize(detections.camera_names.size());
  std::vector<Camera> cams;
  std::vector<View> views;
  ViewGraph graph;
  SolveParams params;
  if (!InitializeIntrinsics(board, detections, options, &cams, summary, error) ||
      !SolveViewPoses(board, detections, options, cams, &views, summary, error) ||
      !BuildViewGraph(views, detections, options, &graph, summary, error))
    return fail();
  if (!InitialParams(views, graph, detections, cams, options, &params, summary, error))
    return fail();
  if (options.estimate_time_offsets && !EstimateImageVelocities(detections, options, &views, error))
    return fail();
  std::vector<Eigen::MatrixXd> covariances, robust_covariances;  // per camera theta
  if (!BundleAdjust(board, detections, options, graph, &views, &params, &covariances,
                    &robust_covariances, summary, error))
    return fail();
  Rigid3d new_from_old;
  if (!WorldFromSolveFrame(options, params, &new_from_old, error)) return fail();
  WriteRigAndBoardPoses(detections, params, options.intrinsics.num_dist, new_from_old, rig,
                        summary);
  if (!covariances.empty())
    DescribeUncertainty(board, views, params, covariances, robust_covariances, detections, options,
                        summary);
  summary->weakest_camera = WeakestCamera(summary->cameras);
  summary->success = true;
  return true;
}

}  // namespace mvcap
