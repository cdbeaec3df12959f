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
};

// Reprojection of one board corner: board -> world -> camera -> pixels.
template <int kDistBlock>
struct CornerCost {
  CornerCost(const Eigen::Vector3d& x_in_board, const Eigen::Vector2d& observed, int num_dist,
             double fixed_aspect, const Eigen::Vector2d& velocity_px_s,
             const Eigen::Vector2d& acceleration_px_s2, double dt_s)
      : x_in_board(x_in_board),
        observed(observed),
        num_dist(num_dist),
        fixed_aspect(fixed_aspect),
        velocity_px_s(velocity_px_s),
        acceleration_px_s2(acceleration_px_s2),
        dt_s(dt_s) {}

  // The board pose is the one at the frameset's reference time; the corner was seen at the
  // camera's logged time plus its offset, so it is compared with the observation moved along its
  // image trajectory (velocity and acceleration) by s = reference - logged - offset.
  template <typename T>
  bool operator()(const T* intr, const T* dist, const T* q_cam, const T* t_cam, const T* q_board,
                  const T* t_board, const T* time_offset_s, const T* warp, T* residual) const {
    // A bent board: the corner moves along the board's z by the two-parameter paraboloid.
    const T x[3] = {T(x_in_board.x()), T(x_in_board.y()),
                    T(x_in_board.z()) + warp[0] * T(warp_basis.x()) + warp[1] * T(warp_basis.y())};
    T x_in_world[3], x_in_cam[3];
    ceres::UnitQuaternionRotatePoint(q_board, x, x_in_world);
    for (int k = 0; k < 3; ++k) x_in_world[k] += t_board[k];
    ceres::UnitQuaternionRotatePoint(q_cam, x_in_world, x_in_cam);
    for (int k = 0; k < 3; ++k) x_in_cam[k] += t_cam[k];
    const T in[4] = {intr[0], fixed_aspect > 0 ? intr[0] * T(fixed_aspect) : intr[1], intr[2], intr[3]};
    T px[2];
    ProjectInCam(in, dist, num_dist, x_in_cam, px);
    const T shift_s = T(dt_s) - time_offset_s[0];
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
};

template <int kDistBlock>
CornerCost<kDistBlock>* NewCornerCost(const Eigen::Vector3d& X, const Eigen::Vector2d& warp_basis,
                                      const Eigen::Vector2d& obs, int num_dist, double fixed_aspect,
                                      const Eigen::Vector2d& velocity_px_s,
                                      const Eigen::Vector2d& acceleration_px_s2, double dt_s) {
  auto* cost = new CornerCost<kDistBlock>(X, obs, num_dist, fixed_aspect, velocity_px_s,
                                          acceleration_px_s2, dt_s);
  cost->warp_basis = warp_basis;
  return cost;
}

// The board warp's basis at a corner of the board (see CornerCost::warp_basis).
Eigen::Vector2d WarpBasis(const Board& board, const Eigen::Vector3d& x_in_board) {
  const Eigen::Vector2d size = board.SizeM();
  const double u = 2 * x_in_board.x() / size.x() - 1, v = 2 * x_in_board.y() / size.y() - 1;
  return Eigen::Vector2d(1 - u * u, 1 - v * v);
}

ceres::CostFunction* MakeCost(int num_dist, const Eigen::Vector3d& X, const Eigen::Vector2d& warp_basis,
                              const Eigen::Vector2d& obs, double fixed_aspect,
                              const Eigen::Vector2d& velocity_px_s,
                              const Eigen::Vector2d& acceleration_px_s2, double dt_s) {
  switch (num_dist) {
    case 0:
    case 1:
      return new ceres::AutoDiffCostFunction<CornerCost<1>, 2, 4, 1, 4, 3, 4, 3, 1, 2>(
          NewCornerCost<1>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                            acceleration_px_s2, dt_s));
    case 4:
      return new ceres::AutoDiffCostFunction<CornerCost<4>, 2, 4, 4, 4, 3, 4, 3, 1, 2>(
          NewCornerCost<4>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                            acceleration_px_s2, dt_s));
    case 5:
      return new ceres::AutoDiffCostFunction<CornerCost<5>, 2, 4, 5, 4, 3, 4, 3, 1, 2>(
          NewCornerCost<5>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                            acceleration_px_s2, dt_s));
    case 8:
      return new ceres::AutoDiffCostFunction<CornerCost<8>, 2, 4, 8, 4, 3, 4, 3, 1, 2>(
          NewCornerCost<8>(X, warp_basis, obs, num_dist, fixed_aspect, velocity_px_s,
                            acceleration_px_s2, dt_s));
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
  PoseParams pose;
  double time_offset_s = 0;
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
                                    const std::map<int, std::vector<int>>& frame_views, int a, int b) {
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

const IntrinsicsPrior* FindPrior(const std::vector<IntrinsicsPrior>& priors, const std::string& name) {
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

// Per camera, over its views in the solve: the median depth of the board centre (m) and the
// median tilt of the board against the optical axis (deg).
void MedianViewGeometry(const std::vector<View>& views, const std::vector<CamParams>& cp,
                        const std::map<int, PoseParams>& board_pose, const Board& board,
                        std::vector<double>* depth_m, std::vector<double>* tilt_deg) {
  const int nc = static_cast<int>(cp.size());
  std::vector<std::vector<double>> depth(nc), tilt(nc);
  const Eigen::Vector2d size = board.SizeM();
  const Eigen::Vector3d centre_in_board(size.x() / 2, size.y() / 2, 0);
  for (const View& v : views) {
    const Rigid3d cam_from_board = cp[v.cam].pose.Get() * board_pose.at(v.frame).Get();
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

// Per camera the mean residual (projected - observed) of its inlier corners per cell of a grid
// over the image, and the count-weighted RMS of the cell means over the cells with at least
// kMinCellCorners corners: the systematic part of the residuals.
void FillResidualMaps(const Board& board, const std::vector<View>& views,
                      const std::vector<CamParams>& cp, const std::map<int, PoseParams>& board_pose,
                      const std::vector<std::vector<double>>& view_err, double thr,
                      const double* board_warp_m, const TakeDetections& detections, int nd,
                      RigCalibrationSummary* summary) {
  constexpr int kCols = 16, kMinCellCorners = 3;
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  for (size_t c = 0; c < cp.size(); ++c) {
    CameraCalibrationStats& st = summary->cameras[c];
    st.residual_map_cols = kCols;
    st.residual_map_rows = std::max(
        1, static_cast<int>(std::lround(kCols * static_cast<double>(detections.image_heights[c]) /
                                        detections.image_widths[c])));
    st.residual_map_px.assign(static_cast<size_t>(kCols) * st.residual_map_rows, Eigen::Vector2d::Zero());
    st.residual_map_count.assign(st.residual_map_px.size(), 0);
  }
  for (size_t i = 0; i < views.size(); ++i) {
    const View& v = views[i];
    const CamParams& c = cp[v.cam];
    const PoseParams& b = board_pose.at(v.frame);
    CameraCalibrationStats& st = summary->cameras[v.cam];
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (view_err[i][k] > thr) continue;
      CornerCost<8> cost(corners.row(v.ids[k]).transpose(), v.px[k], nd, c.aspect,
                         v.velocity_px_s[k], v.acceleration_px_s2[k], v.dt_s);
      cost.warp_basis = WarpBasis(board, cost.x_in_board);
      double r[2];
      cost(c.intr, c.dist, c.pose.q, c.pose.t, b.q, b.t, &c.time_offset_s, board_warp_m, r);
      const int col = std::clamp(static_cast<int>((v.px[k].x() + 0.5) * st.residual_map_cols /
                                                  detections.image_widths[v.cam]),
                                 0, st.residual_map_cols - 1);
      const int row = std::clamp(static_cast<int>((v.px[k].y() + 0.5) * st.residual_map_rows /
                                                  detections.image_heights[v.cam]),
                                 0, st.residual_map_rows - 1);
      const size_t cell = static_cast<size_t>(row) * st.residual_map_cols + col;
      st.residual_map_px[cell] += Eigen::Vector2d(r[0], r[1]);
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

// The summary's uncertainty from the covariances of the final solve (unit residual variance),
// scaled by sigma^2, with each camera in the gauge (solve) frame.
void DescribeUncertainty(const Board& board, const std::vector<View>& views,
                         const std::vector<CamParams>& cp, const std::map<int, PoseParams>& board_pose,
                         const std::vector<Eigen::MatrixXd>& covariances,
                         const std::vector<Eigen::MatrixXd>& robust_covariances,
                         const TakeDetections& detections, const RigCalibrationOptions& options,
                         RigCalibrationSummary* summary) {
  std::vector<double> depth_m, tilt_deg;
  MedianViewGeometry(views, cp, board_pose, board, &depth_m, &tilt_deg);
  CalibrationUncertainty& u = summary->uncertainty;
  u.computed = true;
  u.message = "computed";
  u.gauge_camera = detections.camera_names[0];
  u.frame_clustered = options.uncertainty.frame_clustered;
  const double sigma2 = u.sigma_px * u.sigma_px;
  const int nd = options.intrinsics.num_dist;
  for (size_t c = 0; c < cp.size(); ++c) {
    Camera cam;
    cam.name = detections.camera_names[c];
    cam.image_width = detections.image_widths[c];
    cam.image_height = detections.image_heights[c];
    cam.K(0, 0) = cp[c].intr[0];
    cam.K(1, 1) = cp[c].aspect > 0 ? cp[c].intr[0] * cp[c].aspect : cp[c].intr[1];
    cam.K(0, 2) = cp[c].intr[2];
    cam.K(1, 2) = cp[c].intr[3];
    cam.dist.assign(cp[c].dist, cp[c].dist + nd);
    cam.cam_from_world = cp[c].pose.Get();
    const CameraUncertainty iid =
        DescribeCameraUncertainty(cam, sigma2 * covariances[c], depth_m[c], options.uncertainty);
    CameraUncertainty cu = iid;
    if (options.uncertainty.frame_clustered) {
      // The more cautious of the two: the clustered one is itself noisy with few frames.
      const CameraUncertainty clustered =
          DescribeCameraUncertainty(cam, robust_covariances[c], depth_m[c], options.uncertainty);
      if (clustered.fx_std_px >= iid.fx_std_px) cu = clustered;
    }
    cu.iid_focal_std_percent = iid.focal_std_percent;
    cu.iid_fx_std_px = iid.fx_std_px;
    cu.iid_rotation_std_deg = iid.rotation_std_deg;
    cu.iid_centre_std_mm = iid.centre_std_mm;
    cu.median_tilt_deg = tilt_deg[c];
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

}  // namespace

void RigCalibrationOptions::Check() const {
  intrinsics.Check();
  uncertainty.Check();
  if (!(loss_scale_px > 0)) throw std::invalid_argument("RigCalibrationOptions: loss_scale_px must be > 0");
  if (!(outlier_min_px > 0) || !(outlier_sigmas > 0) || outlier_rounds < 0)
    throw std::invalid_argument("RigCalibrationOptions: bad outlier settings");
  if (!(max_pnp_rms_px > 0)) throw std::invalid_argument("RigCalibrationOptions: max_pnp_rms_px must be > 0");
  if (min_frames_per_camera < 1 || min_shared_frames < 1)
    throw std::invalid_argument("RigCalibrationOptions: frame minimums must be >= 1");
  if (floor_frame < -1) throw std::invalid_argument("RigCalibrationOptions: floor_frame must be >= -1");
  if (!(max_time_offset_s > 0) || !(max_velocity_gap_s > 0))
    throw std::invalid_argument(
        "RigCalibrationOptions: max_time_offset_s and max_velocity_gap_s must be > 0");
  if (max_iterations < 1 || num_threads < 1)
    throw std::invalid_argument("RigCalibrationOptions: max_iterations and num_threads must be >= 1");
}

std::string RigCalibrationSummary::BriefReport() const {
  std::ostringstream os;
  if (!success) {
    os << "Rig calibration failed: " << termination;
    return os.str();
  }
  int obs = 0;
  for (const CameraCalibrationStats& c : cameras) obs += c.observations;
  os << "Rig calibration " << termination << " after " << iterations << " iterations (cost "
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
  const int nc = static_cast<int>(detections.camera_names.size());
  if (nc == 0) throw std::invalid_argument("CalibrateRig: no cameras");
  if (detections.per_camera.size() != static_cast<size_t>(nc) ||
      detections.image_widths.size() != static_cast<size_t>(nc) ||
      detections.image_heights.size() != static_cast<size_t>(nc))
    throw std::invalid_argument("CalibrateRig: detections have inconsistent sizes");
  *summary = RigCalibrationSummary();
  auto fail = [&](const std::string& msg) {
    summary->termination = msg;
    *error = msg;
    return false;
  };
  if (options.floor_frame >= detections.num_frames)
    return fail("floor frame " + std::to_string(options.floor_frame) + " is past the take's last frame (" +
                std::to_string(detections.num_frames) + " frames: 0.." +
                std::to_string(detections.num_frames - 1) + ")");
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  const Eigen::MatrixX3d corners_in_side = board.CornersInSide();
  const int per_side = board.NumCornersPerSide();
  const int nd = options.intrinsics.num_dist;
  summary->cameras.resize(nc);

  // 1. Intrinsics per camera.
  std::vector<Camera> cams(nc);
  for (int c = 0; c < nc; ++c) {
    const std::string& name = detections.camera_names[c];
    CameraCalibrationStats& st = summary->cameras[c];
    st.name = name;
    cams[c].name = name;
    const int accepted = detections.NumAccepted(c);
    for (const BoardDetection& d : detections.per_camera[c])
      if (!d.ok() && d.rejected != "board not found" && d.rejected != "not processed") ++st.frames_rejected;
    // The most common rejection reason, for the messages below.
    std::map<std::string, int> reasons;
    for (const BoardDetection& d : detections.per_camera[c])
      if (!d.ok() && d.rejected != "board not found" && d.rejected != "not processed")
        ++reasons[d.rejected.substr(0, d.rejected.find(" ("))];
    std::string why;
    if (!reasons.empty()) {
      const auto top = std::max_element(reasons.begin(), reasons.end(),
                                        [](const auto& a, const auto& b) { return a.second < b.second; });
      why = " (" + std::to_string(st.frames_rejected) + " detections rejected, mostly '" + top->first +
            "')";
    }
    const bool inconsistent = reasons.count("inconsistent geometry") > 0;
    if (accepted == 0)
      return fail("camera " + name + ": never sees the board" + why +
                  (inconsistent ? "; does board.yaml match the printed board?"
                                : "; check its view, focus and exposure, and board.yaml"));
    if (accepted < options.min_frames_per_camera)
      return fail("camera " + name + ": only " + std::to_string(accepted) +
                  " accepted board views (need " + std::to_string(options.min_frames_per_camera) + ")" +
                  why + "; record more frames with the board in its view, and check board.yaml");
    const IntrinsicsPrior* prior = FindPrior(options.intrinsics_priors, name);
    if (prior) {
      if (prior->camera.image_width != detections.image_widths[c] ||
          prior->camera.image_height != detections.image_heights[c] ||
          static_cast<int>(prior->camera.dist.size()) != nd)
        return fail("camera " + name + ": the intrinsics from " + prior->source + " are for " +
                    std::to_string(prior->camera.image_width) + "x" +
                    std::to_string(prior->camera.image_height) + " images with " +
                    std::to_string(prior->camera.dist.size()) + " distortion coefficients, the take has " +
                    std::to_string(detections.image_widths[c]) + "x" +
                    std::to_string(detections.image_heights[c]) + " and the model " + std::to_string(nd));
      cams[c] = prior->camera;
      cams[c].name = name;
      st.intrinsics_source = prior->source + (IntrinsicsFixed(options, name) ? ", fixed" : ", prior");
      continue;
    }
    const int known = options.initial_intrinsics.Find(name);
    if (known >= 0) {
      st.intrinsics_source = IntrinsicsFixed(options, name) ? "given, fixed" : "given, refined";
      const Camera& k = options.initial_intrinsics.cameras[known];
      if (k.image_width != detections.image_widths[c] || k.image_height != detections.image_heights[c])
        return fail("camera " + name + ": the given intrinsics are for " + std::to_string(k.image_width) +
                    "x" + std::to_string(k.image_height) + " images but the take has " +
                    std::to_string(detections.image_widths[c]) + "x" +
                    std::to_string(detections.image_heights[c]));
      if (static_cast<int>(k.dist.size()) > nd)
        return fail("camera " + name + ": the given intrinsics have " + std::to_string(k.dist.size()) +
                    " distortion coefficients, more than the model's " + std::to_string(nd));
      cams[c].K = k.K;
      cams[c].dist = k.dist;
      cams[c].dist.resize(nd, 0.0);
      cams[c].image_width = k.image_width;
      cams[c].image_height = k.image_height;
      continue;
    }
    IntrinsicsSummary is;
    if (!CalibrateIntrinsics(board, detections.per_camera[c], detections.image_widths[c],
                             detections.image_heights[c], options.intrinsics, &cams[c], &is, error)) {
      summary->termination = *error;
      return false;
    }
    st.intrinsics_rms_px = is.rms_px;
    st.intrinsics_source = "calibrated from this take";
  }

  // 2. Per-view PnP.
  std::vector<View> views;
  for (int c = 0; c < nc; ++c) {
    cv::Mat K, dist;
    cv::eigen2cv(cams[c].K, K);
    dist = cv::Mat(1, nd, CV_64F);
    for (int k = 0; k < nd; ++k) dist.at<double>(0, k) = cams[c].dist[k];
    for (size_t f = 0; f < detections.per_camera[c].size(); ++f) {
      const BoardDetection& d = detections.per_camera[c][f];
      if (!d.ok() || d.ids.size() < 4) continue;
      if (!CornersSpanPlane(board, d)) {
        ++summary->cameras[c].frames_rejected;
        continue;
      }
      // PnP in the frame of the side the camera sees (z = 0 there; a detection holds one side).
      std::vector<cv::Point3d> obj;
      std::vector<cv::Point2d> img;
      const int side = board.SideOfCorner(d.ids[0]);
      for (size_t k = 0; k < d.ids.size(); ++k) {
        if (d.ids[k] < 0 || d.ids[k] >= corners.rows())
          throw std::invalid_argument("CalibrateRig: corner id out of range");
        if (board.SideOfCorner(d.ids[k]) != side)
          throw std::invalid_argument("CalibrateRig: a detection mixes both sides of the board");
        const int id = d.ids[k] % per_side;
        obj.emplace_back(corners_in_side(id, 0), corners_in_side(id, 1), 0.0);
        img.emplace_back(d.corners_px[k].x(), d.corners_px[k].y());
      }
      cv::Mat rvec, tvec;
      bool ok = false;
      std::vector<bool> inlier(obj.size(), true);
      auto pnp_rms = [&](const cv::Mat& r, const cv::Mat& t) {
        std::vector<cv::Point2d> proj;
        cv::projectPoints(obj, r, t, K, dist, proj);
        double sq = 0;
        int n = 0;
        for (size_t k = 0; k < proj.size(); ++k) {
          const double e = cv::norm(proj[k] - img[k]);
          if (!inlier[k]) continue;
          sq += e * e;
          ++n;
        }
        return n ? std::sqrt(sq / n) : 1e9;
      };
      double rms = 1e9;
      try {
        ok = cv::solvePnP(obj, img, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE);
        if (ok) cv::solvePnPRefineLM(obj, img, K, dist, rvec, tvec);
        if (ok) rms = pnp_rms(rvec, tvec);
        if (ok && rms > options.max_pnp_rms_px && obj.size() >= 6) {
          // A few bad corners: RANSAC keeps the view and marks them (the bundle adjustment's
          // outlier rounds judge every corner again).
          std::vector<int> inl;
          cv::Mat r2, t2;
          if (cv::solvePnPRansac(obj, img, K, dist, r2, t2, false, 200,
                                 static_cast<float>(options.max_pnp_rms_px), 0.99, inl,
                                 cv::SOLVEPNP_IPPE) &&
              inl.size() >= std::max<size_t>(4, obj.size() * 7 / 10)) {
            std::fill(inlier.begin(), inlier.end(), false);
            std::vector<cv::Point3d> obj_in;
            std::vector<cv::Point2d> img_in;
            for (int k : inl) {
              inlier[k] = true;
              obj_in.push_back(obj[k]);
              img_in.push_back(img[k]);
            }
            cv::solvePnPRefineLM(obj_in, img_in, K, dist, r2, t2);
            rvec = r2;
            tvec = t2;
            rms = pnp_rms(rvec, tvec);
          }
        }
      } catch (const cv::Exception&) {
        ok = false;
      }
      CameraCalibrationStats& st = summary->cameras[c];
      if (!ok) {
        ++st.frames_rejected;
        continue;
      }
      View v;
      v.cam = c;
      v.frame = static_cast<int>(f);
      const Rigid3d cam_from_side = FromRvecTvec(rvec, tvec);
      v.cam_from_board = cam_from_side * board.BoardFromSide(side).Inverse();
      // The camera must be on the printed (-z) side of the pattern it sees and the board in
      // front of it.
      const Eigen::Vector3d centre_in_side = cam_from_side.Inverse().translation;
      if (rms > options.max_pnp_rms_px || centre_in_side.z() >= 0 || tvec.at<double>(2) <= 0) {
        ++st.frames_rejected;
        continue;
      }
      v.ids = d.ids;
      v.px = d.corners_px;
      v.inlier = inlier;
      v.velocity_px_s.assign(v.ids.size(), Eigen::Vector2d::Zero());
      v.acceleration_px_s2.assign(v.ids.size(), Eigen::Vector2d::Zero());
      views.push_back(std::move(v));
    }
  }
  for (int c = 0; c < nc; ++c) {
    int n = 0;
    for (const View& v : views) n += v.cam == c;
    if (n < options.min_frames_per_camera)
      return fail("camera " + detections.camera_names[c] + ": only " + std::to_string(n) +
                  " board views consistent with its intrinsics (need " +
                  std::to_string(options.min_frames_per_camera) +
                  "); does board.yaml match the printed board?");
  }

  // 3. View graph.
  std::map<int, std::vector<int>> frame_views;  // frame -> indices into views
  for (size_t i = 0; i < views.size(); ++i) frame_views[views[i].frame].push_back(static_cast<int>(i));
  std::vector<std::vector<int>> count(nc, std::vector<int>(nc, 0));
  for (const auto& [f, vs] : frame_views)
    for (size_t i = 0; i < vs.size(); ++i)
      for (size_t j = i + 1; j < vs.size(); ++j) {
        ++count[views[vs[i]].cam][views[vs[j]].cam];
        ++count[views[vs[j]].cam][views[vs[i]].cam];
      }
  // 4. Maximum spanning tree (Prim) from camera 0.
  std::vector<int> parent(nc, -1);
  std::vector<bool> in_tree(nc, false);
  in_tree[0] = true;
  for (int step = 1; step < nc; ++step) {
    int best_a = -1, best_b = -1, best_w = 0;
    for (int a = 0; a < nc; ++a) {
      if (!in_tree[a]) continue;
      for (int b = 0; b < nc; ++b)
        if (!in_tree[b] && count[a][b] >= options.min_shared_frames && count[a][b] > best_w) {
          best_w = count[a][b];
          best_a = a;
          best_b = b;
        }
    }
    if (best_b < 0) {
      std::string missing;
      for (int b = 0; b < nc; ++b)
        if (!in_tree[b]) missing += (missing.empty() ? "" : ", ") + detections.camera_names[b];
      return fail("camera " + missing.substr(0, missing.find(',')) +
                  ": shares no frames (at least " + std::to_string(options.min_shared_frames) +
                  ") with the calibrated cameras (unconnected: " + missing +
                  "); move the board where it and a neighbouring camera see it at the same time");
    }
    in_tree[best_b] = true;
    parent[best_b] = best_a;
  }
  for (int a = 0; a < nc; ++a)
    for (int b = a + 1; b < nc; ++b)
      if (count[a][b] > 0)
        summary->pairs.push_back({a, b, count[a][b], parent[b] == a || parent[a] == b});

  // 5. Initial cam_from_world along the tree (in the order cameras joined it).
  std::vector<CamParams> cp(nc);
  std::vector<Rigid3d> cam_from_world(nc);
  std::vector<bool> placed(nc, false);
  placed[0] = true;
  for (int round = 0; round < nc; ++round) {
    for (int b = 0; b < nc; ++b) {
      if (placed[b] || !placed[parent[b]]) continue;
      const int a = parent[b];
      const RelativePoseConsensus rel =
          RelativePoseByConsensus(PairCandidates(views, frame_views, a, b));
      cam_from_world[b] = rel.b_from_a * cam_from_world[a];
      placed[b] = true;
    }
  }
  // Board poses from the view with the most corners.
  std::map<int, PoseParams> board_pose;
  for (const auto& [f, vs] : frame_views) {
    int best = vs[0];
    for (int i : vs)
      if (views[i].ids.size() > views[best].ids.size()) best = i;
    board_pose[f].Set(cam_from_world[views[best].cam].Inverse() * views[best].cam_from_board);
  }
  for (int c = 0; c < nc; ++c) {
    cp[c].intr[0] = cams[c].fx();
    cp[c].intr[1] = cams[c].fy();
    cp[c].intr[2] = cams[c].cx();
    cp[c].intr[3] = cams[c].cy();
    for (int k = 0; k < nd; ++k) cp[c].dist[k] = cams[c].dist[k];
    if (options.intrinsics.fix_aspect_ratio) cp[c].aspect = cams[c].fy() / cams[c].fx();
    cp[c].pose.Set(cam_from_world[c]);
  }

  // 5b. Time-offset model: image velocities from the same camera's neighbouring frames.
  const bool time_model = options.estimate_time_offsets;
  if (time_model) {
    if (detections.timestamps_ns.size() != static_cast<size_t>(nc))
      return fail("time offsets: the detections carry no capture timestamps (re-run detection)");
    for (int c = 0; c < nc; ++c)
      if (static_cast<int64_t>(detections.timestamps_ns[c].size()) != detections.num_frames)
        return fail("camera " + detections.camera_names[c] +
                    ": time offsets need a capture timestamp for every frame");
    const auto t_s = [&](int c, int f) { return 1e-9 * detections.timestamps_ns[c][f]; };
    for (View& v : views) {
      double ref = 0;
      for (int c = 0; c < nc; ++c) ref += t_s(c, v.frame);
      v.dt_s = ref / nc - t_s(v.cam, v.frame);
      // The nearest processed frame before (step -1) or after (+1) the view, within the gap
      // (with --frame-step the neighbours are frame_step apart); -1 if none.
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
      for (size_t k = 0; k < v.ids.size(); ++k) {
        Eigen::Vector2d before = Eigen::Vector2d::Zero(), after = Eigen::Vector2d::Zero();
        const bool b = seen_at(fb, v.ids[k], &before);
        const bool a = seen_at(fa, v.ids[k], &after);
        const double t = t_s(v.cam, v.frame);
        Eigen::Vector2d vel = Eigen::Vector2d::Zero(), acc = Eigen::Vector2d::Zero();
        if (a && b) {
          // The parabola through the three samples (unequal spacing): its slope and curvature
          // at the view's own time.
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
  }

  // 6. Bundle adjustment with outlier rounds.
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Eigen::MatrixXd> covariances;  // per camera theta, unit residual variance
  std::vector<Eigen::MatrixXd> robust_covariances;  // per camera theta, clustered by frame
  double board_warp_m[2] = {0, 0};  // paraboloid along the board's x and y (estimate_board_warp)
  ceres::Solver::Summary ceres_summary;
  bool first = true;
  for (int round = 0; round <= options.outlier_rounds; ++round) {
    ceres::Problem::Options popt;
    popt.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popt);
    ceres::HuberLoss loss(options.loss_scale_px);
    ceres::QuaternionManifold quat;
    std::vector<std::unique_ptr<ceres::Manifold>> subsets;
    const int dist_block = std::max(nd, 1);
    for (const View& v : views) {
      CamParams& c = cp[v.cam];
      PoseParams& b = board_pose[v.frame];
      for (size_t k = 0; k < v.ids.size(); ++k) {
        if (!v.inlier[k]) continue;
        const Eigen::Vector3d x = corners.row(v.ids[k]).transpose();
        problem.AddResidualBlock(MakeCost(nd, x, WarpBasis(board, x), v.px[k], c.aspect,
                                          v.velocity_px_s[k], v.acceleration_px_s2[k], v.dt_s),
                                 &loss, c.intr, c.dist, c.pose.q, c.pose.t, b.q, b.t,
                                 &c.time_offset_s, board_warp_m);
      }
    }
    for (int c = 0; c < nc; ++c) {
      if (!problem.HasParameterBlock(cp[c].intr)) continue;
      problem.SetManifold(cp[c].pose.q, &quat);
      const IntrinsicsPrior* prior = FindPrior(options.intrinsics_priors, detections.camera_names[c]);
      const bool fixed = IntrinsicsFixed(options, detections.camera_names[c]);
      if (prior && !fixed)
        problem.AddResidualBlock(MakeIntrinsicsPriorCost(*prior, nd), nullptr, cp[c].intr, cp[c].dist);
      if (fixed) {
        problem.SetParameterBlockConstant(cp[c].intr);
        problem.SetParameterBlockConstant(cp[c].dist);
      } else {
        std::vector<int> const_intr;
        if (options.intrinsics.fix_aspect_ratio) const_intr.push_back(1);
        if (options.intrinsics.fix_principal_point) {
          const_intr.push_back(2);
          const_intr.push_back(3);
        }
        if (!const_intr.empty()) {
          subsets.push_back(std::make_unique<ceres::SubsetManifold>(4, const_intr));
          problem.SetManifold(cp[c].intr, subsets.back().get());
        }
        if (nd == 0) {
          problem.SetParameterBlockConstant(cp[c].dist);
        } else if (options.intrinsics.zero_tangential) {
          subsets.push_back(std::make_unique<ceres::SubsetManifold>(dist_block, std::vector<int>{2, 3}));
          problem.SetManifold(cp[c].dist, subsets.back().get());
        }
      }
    }
    // Gauge: camera 0 is the world frame during the solve; the board fixes the scale. A common
    // time offset of all cameras is absorbed by the board poses, so camera 0's stays 0.
    problem.SetParameterBlockConstant(cp[0].pose.q);
    problem.SetParameterBlockConstant(cp[0].pose.t);
    for (int c = 0; c < nc; ++c) {
      if (!problem.HasParameterBlock(&cp[c].time_offset_s)) continue;
      if (!time_model || c == 0) {
        problem.SetParameterBlockConstant(&cp[c].time_offset_s);
      } else {
        problem.SetParameterLowerBound(&cp[c].time_offset_s, 0, -options.max_time_offset_s);
        problem.SetParameterUpperBound(&cp[c].time_offset_s, 0, options.max_time_offset_s);
      }
    }
    for (auto& [f, b] : board_pose)
      if (problem.HasParameterBlock(b.q)) problem.SetManifold(b.q, &quat);
    if (!options.estimate_board_warp && problem.HasParameterBlock(board_warp_m))
      problem.SetParameterBlockConstant(board_warp_m);

    ceres::Solver::Options sopt;
    sopt.linear_solver_type = ceres::DENSE_SCHUR;
    sopt.num_threads = options.num_threads;
    sopt.max_num_iterations = options.max_iterations;
    sopt.function_tolerance = 1e-10;
    sopt.gradient_tolerance = 1e-12;
    sopt.parameter_tolerance = 1e-10;
    ceres::Solve(sopt, &problem, &ceres_summary);
    if (first) {
      summary->initial_cost = ceres_summary.initial_cost;
      first = false;
    }
    summary->iterations += static_cast<int>(ceres_summary.iterations.size());
    if (!ceres_summary.IsSolutionUsable())
      return fail("bundle adjustment failed: " + ceres_summary.message);

    // Residuals of every corner (inliers and earlier outliers).
    std::vector<double> errs;
    std::vector<std::vector<double>> view_err(views.size());
    for (size_t i = 0; i < views.size(); ++i) {
      const View& v = views[i];
      const CamParams& c = cp[v.cam];
      const PoseParams& b = board_pose[v.frame];
      for (size_t k = 0; k < v.ids.size(); ++k) {
        CornerCost<8> cost(corners.row(v.ids[k]).transpose(), v.px[k], nd, c.aspect,
                           v.velocity_px_s[k], v.acceleration_px_s2[k], v.dt_s);
        cost.warp_basis = WarpBasis(board, cost.x_in_board);
        double r[2];
        cost(c.intr, c.dist, c.pose.q, c.pose.t, b.q, b.t, &c.time_offset_s, board_warp_m, r);
        const double e = std::hypot(r[0], r[1]);
        view_err[i].push_back(e);
        if (v.inlier[k]) errs.push_back(e);
      }
    }
    std::vector<double> sorted = errs;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double sigma = sorted[sorted.size() / 2] / 1.1774;  // median of a 2-D Gaussian norm
    const double thr = std::max(options.outlier_min_px, options.outlier_sigmas * sigma);
    int changed = 0;
    for (size_t i = 0; i < views.size(); ++i)
      for (size_t k = 0; k < views[i].ids.size(); ++k) {
        const bool in = view_err[i][k] <= thr;
        if (in != views[i].inlier[k]) ++changed;
        views[i].inlier[k] = in;
      }
    if (changed == 0 || round == options.outlier_rounds) {
      // Statistics over the inliers of the final solve.
      std::vector<double> sq(nc, 0);
      std::vector<std::vector<BoardDetection>> used(nc);
      double total = 0;
      int total_n = 0;
      for (size_t i = 0; i < views.size(); ++i) {
        const View& v = views[i];
        CameraCalibrationStats& st = summary->cameras[v.cam];
        BoardDetection d;
        for (size_t k = 0; k < v.ids.size(); ++k) {
          if (view_err[i][k] > thr) {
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
      for (int c = 0; c < nc; ++c) {
        CameraCalibrationStats& st = summary->cameras[c];
        st.rms_px = st.observations ? std::sqrt(sq[c] / st.observations) : 0;
        st.coverage = ImageCoverage(used[c], detections.image_widths[c], detections.image_heights[c]);
        total += sq[c];
        total_n += st.observations;
      }
      summary->rms_px = total_n ? std::sqrt(total / total_n) : 0;
      summary->time_offsets_estimated = time_model;
      for (int c = 0; c < nc; ++c) summary->cameras[c].time_offset_ms = 1e3 * cp[c].time_offset_s;
      // Per pair: both cameras' inlier corners at the frames they share.
      for (CameraPairStats& pair : summary->pairs) {
        double pair_sq = 0;
        int pair_n = 0;
        for (const auto& [f, vs] : frame_views) {
          int ia = -1, ib = -1;
          for (int i : vs) {
            if (views[i].cam == pair.a) ia = i;
            if (views[i].cam == pair.b) ib = i;
          }
          if (ia < 0 || ib < 0) continue;
          for (int i : {ia, ib})
            for (double e : view_err[i])
              if (e <= thr) {
                pair_sq += e * e;
                ++pair_n;
              }
        }
        pair.rms_px = pair_n ? std::sqrt(pair_sq / pair_n) : 0;
        const Rigid3d b_from_a = cp[pair.b].pose.Get() * cp[pair.a].pose.Get().Inverse();
        pair.rotation_deg = RotationDifferenceDeg(b_from_a, Rigid3d());
        pair.baseline_m = b_from_a.translation.norm();
        pair.candidates = SpreadAround(b_from_a, PairCandidates(views, frame_views, pair.a, pair.b));
      }
      FillResidualMaps(board, views, cp, board_pose, view_err, thr, board_warp_m, detections, nd,
                       summary);
      if (options.estimate_board_warp) {
        summary->board_warp_estimated = true;
        summary->board_warp_m = Eigen::Vector2d(board_warp_m[0], board_warp_m[1]);
      }
      if (options.uncertainty.enabled) {
        CovarianceBlocks blocks;
        for (int c = 0; c < nc; ++c)
          blocks.cameras.push_back({cp[c].intr, cp[c].dist, cp[c].pose.q, cp[c].pose.t,
                                    &cp[c].time_offset_s, nd, cp[c].aspect});
        blocks.global.push_back(board_warp_m);
        for (auto& [f, b] : board_pose) blocks.local.push_back({b.q, b.t});
        std::string why;
        std::vector<Eigen::MatrixXd> global;
        if (ComputeCameraCovariances(&problem, blocks, options.num_threads, &covariances, &global,
                                     &robust_covariances, &why)) {
          const int dof = ceres_summary.num_residuals - ceres_summary.num_effective_parameters;
          summary->uncertainty.residuals = ceres_summary.num_residuals;
          summary->uncertainty.free_parameters = ceres_summary.num_effective_parameters;
          summary->uncertainty.sigma_px = dof > 0 ? std::sqrt(total / dof) : 0;
          summary->board_warp_std_m =
              summary->uncertainty.sigma_px * global[0].diagonal().cwiseMax(0).cwiseSqrt();
        } else {
          covariances.clear();
          summary->uncertainty.message = why;
        }
      }
      break;
    }
  }
  summary->solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  summary->final_cost = ceres_summary.final_cost;
  summary->num_residuals = ceres_summary.num_residuals;
  summary->ceres_brief_report = ceres_summary.BriefReport();
  summary->termination = ceres_summary.termination_type == ceres::CONVERGENCE ? "converged"
                         : ceres_summary.termination_type == ceres::NO_CONVERGENCE
                             ? "stopped at the iteration limit"
                             : "ended (" + ceres_summary.message + ")";

  // 7. World frame.
  Rigid3d new_from_old;  // identity: world = camera 0
  if (options.floor_frame >= 0) {
    const auto it = board_pose.find(options.floor_frame);
    if (it == board_pose.end())
      return fail("floor frame " + std::to_string(options.floor_frame) +
                  ": no camera saw the board at that frame; pick a frame where the board lies on "
                  "the floor in view of a camera");
    const Rigid3d old_from_board = it->second.Get();
    // Board lying printed side up: world z = -board z, world x = board x.
    const Rigid3d world_from_board(Eigen::Quaterniond(0, 1, 0, 0), Eigen::Vector3d::Zero());
    new_from_old = world_from_board * old_from_board.Inverse();
  }
  rig->cameras.clear();
  for (int c = 0; c < nc; ++c) {
    Camera cam;
    cam.name = detections.camera_names[c];
    cam.image_width = detections.image_widths[c];
    cam.image_height = detections.image_heights[c];
    cam.K = Eigen::Matrix3d::Identity();
    cam.K(0, 0) = cp[c].intr[0];
    cam.K(1, 1) = cp[c].aspect > 0 ? cp[c].intr[0] * cp[c].aspect : cp[c].intr[1];
    cam.K(0, 2) = cp[c].intr[2];
    cam.K(1, 2) = cp[c].intr[3];
    cam.dist.assign(cp[c].dist, cp[c].dist + nd);
    cam.cam_from_world = cp[c].pose.Get() * new_from_old.Inverse();
    rig->cameras.push_back(cam);
  }
  for (const auto& [f, b] : board_pose) {
    summary->board_frames.push_back(f);
    summary->world_from_board.push_back(new_from_old * b.Get());
  }
  if (!covariances.empty())
    DescribeUncertainty(board, views, cp, board_pose, covariances, robust_covariances, detections,
                        options, summary);
  // Weakest camera: the highest RMS.
  summary->weakest_camera = 0;
  for (int c = 1; c < nc; ++c)
    if (summary->cameras[c].rms_px > summary->cameras[summary->weakest_camera].rms_px)
      summary->weakest_camera = c;
  summary->success = true;
  return true;
}

}  // namespace mvcap
