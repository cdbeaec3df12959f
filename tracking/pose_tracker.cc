#include "tracking/pose_tracker.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "calibration/distortion.h"
#include "core/clock.h"
#include "core/parallel_for.h"
#include "render/rasterizer.h"
#include "tracking/interpenetration.h"
#include "tracking/nearest_point_grid.h"
#include "tracking/refreshed_least_squares.h"
#include "tracking/silhouette.h"

namespace mvcap {
namespace {

using Clock = SteadyClock;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Camera at 1/ds resolution: pixel centres map as low = (high + 0.5) / ds - 0.5.
Camera Downsampled(const Camera& c, int ds) {
  Camera out = c;
  const double s = 1.0 / ds;
  out.image_width = c.image_width / ds;
  out.image_height = c.image_height / ds;
  out.K(0, 0) = c.fx() * s;
  out.K(1, 1) = c.fy() * s;
  out.K(0, 2) = (c.cx() + 0.5) * s - 0.5;
  out.K(1, 2) = (c.cy() + 0.5) * s - 0.5;
  return out;
}

struct FastCamera {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double intr[4];
  std::vector<double> dist;
  int width = 0, height = 0;

  explicit FastCamera(const Camera& c = Camera()) {
    R = c.cam_from_world.rotation.toRotationMatrix();
    t = c.cam_from_world.translation;
    intr[0] = c.fx(), intr[1] = c.fy(), intr[2] = c.cx(), intr[3] = c.cy();
    dist = c.dist;
    width = c.image_width, height = c.image_height;
  }
  // Projects; J = d px / d x_world when J != nullptr. False behind the camera.
  bool Project(const Eigen::Vector3d& x, Eigen::Vector2d* px,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const {
    const Eigen::Vector3d xc = R * x + t;
    if (!(xc.z() > 1e-6)) return false;
    const double iz = 1.0 / xc.z();
    const double xn = xc.x() * iz, yn = xc.y() * iz;
    const int nd = static_cast<int>(dist.size());
    double xd, yd;
    DistortNormalized(dist.data(), nd, xn, yn, &xd, &yd);
    (*px)[0] = intr[0] * xd + intr[2];
    (*px)[1] = intr[1] * yd + intr[3];
    if (J) {
      Eigen::Matrix2d JD = Eigen::Matrix2d::Identity();
      if (nd > 0) {
        const double h = 1e-7;
        double ax, ay, bx, by;
        DistortNormalized(dist.data(), nd, xn + h, yn, &ax, &ay);
        DistortNormalized(dist.data(), nd, xn, yn + h, &bx, &by);
        JD << (ax - xd) / h, (bx - xd) / h, (ay - yd) / h, (by - yd) / h;
      }
      Eigen::Matrix<double, 2, 3> dn;
      dn << iz, 0, -xn * iz, 0, iz, -yn * iz;
      Eigen::Matrix2d Kf;
      Kf << intr[0], 0, 0, intr[1];
      *J = Kf * JD * dn * R;
    }
    return true;
  }
};

// Bilinear sample of a CV_32F image with gradient; outside the image, the value grows with the
// distance to the border.
double SampleDt(const cv::Mat& dt, const Eigen::Vector2d& p, Eigen::Vector2d* grad) {
  const double maxx = dt.cols - 1.001, maxy = dt.rows - 1.001;
  const double cx = std::min(maxx, std::max(0.0, p.x()));
  const double cy = std::min(maxy, std::max(0.0, p.y()));
  const int x0 = static_cast<int>(cx), y0 = static_cast<int>(cy);
  const double fx = cx - x0, fy = cy - y0;
  const float* r0 = dt.ptr<float>(y0);
  const float* r1 = dt.ptr<float>(y0 + 1);
  const double v00 = r0[x0], v01 = r0[x0 + 1], v10 = r1[x0], v11 = r1[x0 + 1];
  double v = (1 - fy) * ((1 - fx) * v00 + fx * v01) + fy * ((1 - fx) * v10 + fx * v11);
  Eigen::Vector2d g((1 - fy) * (v01 - v00) + fy * (v11 - v10),
                    (1 - fx) * (v10 - v00) + fx * (v11 - v01));
  const Eigen::Vector2d off(p.x() - cx, p.y() - cy);
  const double extra = off.norm();
  if (extra > 1e-9) {
    v += extra;
    g += off / extra;
  }
  if (grad) *grad = g;
  return v;
}

// IRLS weight and cost of a Huber loss on a residual of norm s.
inline void Huber(double s, double delta, double* weight, double* cost) {
  if (s <= delta) {
    *weight = 1.0;
    *cost = s * s;
  } else {
    *weight = delta / s;
    *cost = 2 * delta * s - delta * delta;
  }
}

struct CameraState {
  Camera full, fit;
  FastCamera fast;
  bool valid = false;
  cv::Mat mask_fit;  // CV_8U
  cv::Mat dt;        // CV_32F: distance to the silhouette, 0 inside
  Eigen::Vector2d dt_origin = Eigen::Vector2d::Zero();  // image pixel of dt's pixel (0, 0)
  std::vector<Eigen::Vector2d> contour;
  std::vector<Eigen::Vector2d> normal;  // per contour sample: unit normal of the image contour
  std::vector<int> match;               // per contour sample: template vertex, -1 none
  cv::Mat model_mask;                   // scratch
  // Per arm: silhouette pixels within the arm's reach around its shoulder, and those of them
  // the template leaves uncovered (more than 2 pixels from it).
  std::array<int, 2> arm_silhouette = {0, 0}, arm_uncovered = {0, 0};
  // Accumulators.
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  double cost = 0;
};

}  // namespace

void TrackerOptions::Check() const {
  if (fit_downsample < 1 || fit_downsample > 8)
    throw std::invalid_argument("TrackerOptions: fit_downsample must be in 1..8");
  if (model_points < 10 || contour_points < 0)
    throw std::invalid_argument("TrackerOptions: model_points >= 10, contour_points >= 0");
  if (torso_iterations < 0 || full_iterations < 1 || refine_iterations < 0)
    throw std::invalid_argument(
        "TrackerOptions: need torso_iterations >= 0, full_iterations >= 1, refine_iterations >= 0");
  if (!(inside_huber_px > 0) || !(cover_huber_px > 0) || !(cover_weight >= 0))
    throw std::invalid_argument("TrackerOptions: Huber scales > 0 and cover_weight >= 0");
  if (!(temporal_rotation_weight >= 0) || !(temporal_translation_weight >= 0) ||
      !(twist_rest_weight >= 0) || !(interpenetration_weight >= 0))
    throw std::invalid_argument("TrackerOptions: prior weights must be >= 0");
  if (!(prediction_damping >= 0 && prediction_damping <= 1))
    throw std::invalid_argument("TrackerOptions: prediction_damping must be in [0, 1]");
  if (!(failure_iou >= 0 && failure_iou <= 1) || failure_cameras < 1)
    throw std::invalid_argument("TrackerOptions: failure_iou in [0, 1], failure_cameras >= 1");
  if (!(failure_iou_drop >= 0 && failure_iou_drop <= 1) || failure_window < 1)
    throw std::invalid_argument("TrackerOptions: failure_iou_drop in [0, 1], failure_window >= 1");
  if (!(hidden_arm_share >= 0 && hidden_arm_share <= 1))
    throw std::invalid_argument("TrackerOptions: hidden_arm_share must be in [0, 1]");
  if (heading_steps < 1 || !(hull_voxel_m > 0) || !(hull_half_extent_m > 0))
    throw std::invalid_argument("TrackerOptions: heading_steps >= 1, hull sizes > 0");
  if (threads < 1) throw std::invalid_argument("TrackerOptions: threads must be >= 1");
}

double TrackFrameSummary::MeanIoU() const {
  double sum = 0;
  int n = 0;
  for (double v : iou)
    if (std::isfinite(v)) sum += v, ++n;
  return n ? sum / n : kNaN;
}

const char* TerminationName(TrackTermination t) {
  switch (t) {
    case TrackTermination::kNotRun:
      return "not run";
    case TrackTermination::kTracked:
      return "tracked";
    case TrackTermination::kInitialized:
      return "initialized";
    case TrackTermination::kReinitialized:
      return "reinitialized";
    case TrackTermination::kRecovered:
      return "recovered";
    case TrackTermination::kNoSilhouettes:
      return "no silhouettes";
  }
  return "?";
}

std::string TrackFrameSummary::BriefReport() const {
  std::ostringstream os;
  os.precision(4);
  os << "Pose fit: " << TerminationName(termination) << ", " << iterations << " iterations, cost "
     << initial_cost << " -> " << final_cost << ", mean IoU " << MeanIoU() << " (";
  for (size_t i = 0; i < iou.size(); ++i) os << (i ? " " : "") << iou[i];
  os << ")";
  if (!skipped.empty()) {
    os << ", skipped:";
    for (const std::string& s : skipped) os << " [" << s << "]";
  }
  return os.str();
}

double SilhouetteIoU(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                     const cv::Mat& mask) {
  if (mask.empty()) return kNaN;
  cv::Mat model;
  RasterizeSilhouette(camera, V, F, RasterOptions(), &model);
  return MaskIoU(model, mask);
}

struct PoseTracker::Impl {
  TrackerOptions options;
  SkinnedMesh body;
  PoseSpace space;
  std::vector<CameraState> cams;
  // Skinning data.
  std::vector<std::array<int, 4>> inf_joint;
  std::vector<std::array<double, 4>> inf_weight;
  std::vector<int> model_points;
  Eigen::VectorXd theta, theta_prev;
  bool initialized = false, have_prev = false, use_temporal = false;
  Eigen::VectorXd theta_pred;
  std::vector<int> torso_dofs, all_dofs;
  std::vector<int> dof_is_rotation, dof_is_twist;
  Eigen::Vector3d rest_root;
  Eigen::MatrixX3d rest_joints;              // #J x 3, world
  std::array<std::vector<int>, 2> arm_dofs;  // per arm: shoulder and elbow DoFs
  std::array<double, 2> lowering_swing = {1,
                                          1};  // per arm: sign of the shoulder swing that lowers it
  std::array<double, 2> arm_uncovered_share = {0, 0};  // at the last UpdateMatches
  std::array<std::array<int, 3>, 2> arm_chain;         // per arm: shoulder, elbow, wrist joints
  InterpenetrationModel interpenetration;
  // Pixels of the current level per pixel of the fit level (fit_downsample / current downsample):
  // residuals are in current pixels; costs are divided by its square and Huber scales multiplied
  // by it, so a level change keeps the balance of image terms and priors.
  double level_scale = 1.0;
  std::vector<std::deque<double>> iou_history;  // per camera, the last frames' IoUs

  // Per-evaluation scratch.
  std::vector<Eigen::Isometry3d> T;
  // D[a][j]: derivative of SkinningTransforms[j] w.r.t. active DoF a (3x4 as Isometry matrix).
  std::vector<std::vector<Eigen::Matrix<double, 3, 4>>> D;
  std::vector<uint64_t> active_moved;

  std::vector<Eigen::Isometry3d> Transforms(const Eigen::VectorXd& th) const {
    return SkinningTransforms(space.skeleton(), space.ToPose(th));
  }

  Eigen::Vector3d SkinVertex(int i) const {
    const Eigen::Vector3d x = body.mesh.V.row(i).transpose();
    Eigen::Vector3d out = x;
    for (int k = 0; k < 4; ++k) {
      const int j = inf_joint[i][k];
      if (j < 0) continue;
      out += inf_weight[i][k] * (T[j] * x - x);
    }
    return out;
  }

  // d v_i / d theta_active, 3 x A.
  void VertexJacobian(int i, Eigen::Matrix<double, 3, Eigen::Dynamic>* J) const {
    const int A = static_cast<int>(active_moved.size());
    J->setZero(3, A);
    const Eigen::Vector4d xh(body.mesh.V(i, 0), body.mesh.V(i, 1), body.mesh.V(i, 2), 1.0);
    for (int k = 0; k < 4; ++k) {
      const int j = inf_joint[i][k];
      if (j < 0) continue;
      const double w = inf_weight[i][k];
      const uint64_t bit = uint64_t{1} << j;
      for (int a = 0; a < A; ++a)
        if (active_moved[a] & bit) J->col(a) += w * (D[a][j] * xh);
    }
  }

  void PrepareDerivatives(const Eigen::VectorXd& th, const std::vector<int>& active) {
    T = Transforms(th);
    const int nj = space.skeleton().num_joints();
    const int A = static_cast<int>(active.size());
    D.assign(A, std::vector<Eigen::Matrix<double, 3, 4>>(nj, Eigen::Matrix<double, 3, 4>::Zero()));
    active_moved.resize(A);
    const double h = 1e-6;
    for (int a = 0; a < A; ++a) {
      const int m = active[a];
      active_moved[a] = space.moved_joints()[m];
      Eigen::VectorXd tp = th, tm = th;
      tp[m] += h;
      tm[m] -= h;
      const auto Tp = Transforms(tp), Tm = Transforms(tm);
      for (int j = 0; j < nj; ++j)
        if (active_moved[a] & (uint64_t{1} << j))
          D[a][j] = (Tp[j].matrix().topRows<3>() - Tm[j].matrix().topRows<3>()) / (2 * h);
    }
  }

  // The transforms T at th, and their derivatives D over `active` when jac.
  void PrepareTransforms(const Eigen::VectorXd& th, const std::vector<int>& active, bool jac) {
    if (jac) {
      PrepareDerivatives(th, active);
    } else {
      T = Transforms(th);
    }
  }

  // The sampled model points at the transforms T (world), and their Jacobians when jac.
  void SkinModelPoints(bool jac, std::vector<Eigen::Vector3d>* pts,
                       std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>>* dpts) const {
    const int P = static_cast<int>(model_points.size());
    pts->resize(P);
    dpts->resize(jac ? P : 0);
    for (int p = 0; p < P; ++p) {
      (*pts)[p] = SkinVertex(model_points[p]);
      if (jac) VertexJacobian(model_points[p], &(*dpts)[p]);
    }
  }

  // The image residuals of camera cs at the transforms T (D when jac) and the current matches,
  // handed to `sink`, in fit-level pixels:
  //  - sink.Inside(p, v, row): model point p projects v > 0 pixels outside the silhouette
  //    (row = dv / dtheta_active when jac, else null);
  //  - sink.Cover(k, r, J): contour sample k is r (2-vector) from its matched outline vertex
  //    (only the offset across the contour with point-to-line), J = dr / dtheta_active or null.
  // Points behind the camera and unmatched samples are not handed on.
  template <typename Sink>
  void CameraResiduals(const CameraState& cs, const std::vector<Eigen::Vector3d>& pts,
                       const std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>>& dpts, bool jac,
                       int A, Sink* sink) const {
    if (!cs.valid) return;
    Eigen::Vector2d px, grad;
    Eigen::Matrix<double, 2, 3> Jp;
    Eigen::RowVectorXd row(A);
    for (size_t p = 0; p < pts.size(); ++p) {
      if (!cs.fast.Project(pts[p], &px, jac ? &Jp : nullptr)) continue;
      const double v = SampleDt(cs.dt, px - cs.dt_origin, &grad) - 0.5;
      if (v <= 0) continue;
      if (jac) row.noalias() = (grad.transpose() * Jp) * dpts[p];
      sink->Inside(static_cast<int>(p), v, jac ? &row : nullptr);
    }
    Eigen::Matrix<double, 3, Eigen::Dynamic> dv;
    Eigen::Matrix<double, 2, Eigen::Dynamic> J2(2, A);
    for (size_t k = 0; k < cs.contour.size(); ++k) {
      const int vi = cs.match[k];
      if (vi < 0) continue;
      const Eigen::Vector3d x = SkinVertex(vi);
      if (!cs.fast.Project(x, &px, jac ? &Jp : nullptr)) continue;
      Eigen::Vector2d r = px - cs.contour[k];
      const bool to_line = options.cover_point_to_line && cs.normal[k].squaredNorm() > 0;
      // Point to line: only the offset across the image contour counts (the template's
      // outline vertices are several pixels apart along it).
      if (to_line) r = cs.normal[k] * cs.normal[k].dot(r);
      if (jac) {
        VertexJacobian(vi, &dv);
        J2.noalias() = Jp * dv;
        if (to_line) J2 = cs.normal[k] * (cs.normal[k].transpose() * J2);
      }
      sink->Cover(static_cast<int>(k), r, jac ? &J2 : nullptr);
    }
  }

  // Robust scales and weights of the image terms at the current level.
  double InsideScale() const { return options.inside_huber_px * level_scale; }
  double CoverScale() const { return options.cover_huber_px * level_scale; }
  double InsideWeight() const { return 1.0 / (level_scale * level_scale); }
  double CoverWeight() const { return options.cover_weight * InsideWeight(); }

  // Accumulates a camera's Huber cost and Gauss-Newton system (IRLS weights) into cs.
  struct NormalEquationSink {
    CameraState* cs;
    double inside_scale, inside_weight, cover_scale, cover_weight;
    void Inside(int, double v, const Eigen::RowVectorXd* row) {
      double w, cost;
      Huber(v, inside_scale, &w, &cost);
      cs->cost += cost * inside_weight;
      if (!row) return;
      cs->H.selfadjointView<Eigen::Lower>().rankUpdate(row->transpose(), w * inside_weight);
      cs->g.noalias() += (w * v * inside_weight) * row->transpose();
    }
    void Cover(int, const Eigen::Vector2d& r, const Eigen::Matrix<double, 2, Eigen::Dynamic>* J2) {
      double w, cost;
      Huber(r.norm(), cover_scale, &w, &cost);
      cs->cost += cover_weight * cost;
      if (!J2) return;
      cs->H.selfadjointView<Eigen::Lower>().rankUpdate(J2->transpose(), w * cover_weight);
      cs->g.noalias() += (w * cover_weight) * (J2->transpose() * r);
    }
  };

  // The temporal prior's weight and target, and the twist prior's weight, of DoF m.
  void PriorOf(int m, double* w_prior, double* target, double* w_twist) const {
    *w_prior = 0;
    *target = 0;
    if (use_temporal) {
      *w_prior = dof_is_rotation[m] ? options.temporal_rotation_weight
                                    : options.temporal_translation_weight;
      *target = theta_pred[m];
    }
    *w_twist = dof_is_twist[m] ? options.twist_rest_weight : 0.0;
  }

  // Cost (and Gauss-Newton system over `active` when jac) at th with the current matches.
  double Evaluate(const Eigen::VectorXd& th, const std::vector<int>& active, bool jac,
                  Eigen::MatrixXd* H, Eigen::VectorXd* g) {
    const int A = static_cast<int>(active.size());
    PrepareTransforms(th, active, jac);
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> dpts;
    SkinModelPoints(jac, &pts, &dpts);
    ParallelForPooled(static_cast<int>(cams.size()), options.threads, [&](int c) {
      CameraState& cs = cams[c];
      cs.cost = 0;
      if (jac) {
        cs.H.setZero(A, A);
        cs.g.setZero(A);
      }
      NormalEquationSink sink{&cs, InsideScale(), InsideWeight(), CoverScale(), CoverWeight()};
      CameraResiduals(cs, pts, dpts, jac, A, &sink);
    });
    double cost = 0;
    if (jac) {
      H->setZero(A, A);
      g->setZero(A);
    }
    for (const CameraState& cs : cams) {
      cost += cs.cost;
      if (jac && cs.valid) {
        *H += cs.H;
        *g += cs.g;
      }
    }
    if (jac) *H = H->selfadjointView<Eigen::Lower>();
    for (int a = 0; a < A; ++a) {
      const int m = active[a];
      double w_prior, target, w_twist;
      PriorOf(m, &w_prior, &target, &w_twist);
      const double e = th[m] - target;
      cost += w_prior * e * e;
      if (jac) {
        (*H)(a, a) += w_prior;
        (*g)[a] += w_prior * e;
      }
      if (w_twist > 0) {
        cost += w_twist * th[m] * th[m];
        if (jac) {
          (*H)(a, a) += w_twist;
          (*g)[a] += w_twist * th[m];
        }
      }
    }
    cost += InterpenetrationCost(active, jac, H, g);
    return cost;
  }

  // The posed standard joints at the transforms T, and their Jacobians over the active DoFs
  // when jac (3 x A each).
  Eigen::MatrixX3d PosedJoints(bool jac, int A, std::vector<PointJacobian>* djoints) const {
    const int nj = static_cast<int>(T.size());
    Eigen::MatrixX3d joints(nj, 3);
    djoints->resize(jac ? nj : 0);
    for (int j = 0; j < nj; ++j) {
      const Eigen::Vector4d xh(rest_joints(j, 0), rest_joints(j, 1), rest_joints(j, 2), 1.0);
      joints.row(j) = (T[j] * xh.head<3>()).transpose();
      if (!jac) continue;
      (*djoints)[j].setZero(3, A);
      for (int a = 0; a < A; ++a)
        if (active_moved[a] & (uint64_t{1} << j)) (*djoints)[j].col(a) = D[a][j] * xh;
    }
    return joints;
  }

  // The arms-out-of-the-torso prior at the transforms in T (and D when jac).
  double InterpenetrationCost(const std::vector<int>& active, bool jac, Eigen::MatrixXd* H,
                              Eigen::VectorXd* g) const {
    if (options.interpenetration_weight <= 0) return 0;
    std::vector<PointJacobian> djoints;
    const Eigen::MatrixX3d joints = PosedJoints(jac, static_cast<int>(active.size()), &djoints);
    return interpenetration.Evaluate(joints, jac ? &djoints : nullptr,
                                     options.interpenetration_weight, H, g);
  }

  // The layout of the Ceres problem over `active` at the current level: per camera one inside
  // block per model point, then per camera one 2-row cover block per contour sample, then per
  // active DoF a temporal and a twist block, then one block per interpenetration probe.
  std::vector<RefreshedBlock> ResidualBlocks(int A) const {
    std::vector<RefreshedBlock> blocks;
    for (size_t c = 0; c < cams.size(); ++c)
      blocks.insert(blocks.end(), model_points.size(),
                    RefreshedBlock{1, InsideScale(), InsideWeight()});
    for (const CameraState& cs : cams)
      blocks.insert(blocks.end(), cs.contour.size(),
                    RefreshedBlock{2, CoverScale(), CoverWeight()});
    blocks.insert(blocks.end(), 2 * A, RefreshedBlock{1, 0, 1});
    if (options.interpenetration_weight > 0)
      blocks.insert(blocks.end(), interpenetration.probes.size(), RefreshedBlock{1, 0, 1});
    return blocks;
  }

  // Writes a camera's residuals into the rows of the Ceres layout (zero where none).
  struct RowSink {
    Eigen::VectorXd* values;
    RowMajorMatrix* J;
    int inside_row, cover_row;
    void Inside(int p, double v, const Eigen::RowVectorXd* row) {
      (*values)[inside_row + p] = v;
      if (row) J->row(inside_row + p) = *row;
    }
    void Cover(int k, const Eigen::Vector2d& r,
               const Eigen::Matrix<double, 2, Eigen::Dynamic>* J2) {
      values->segment<2>(cover_row + 2 * k) = r;
      if (J2) J->middleRows<2>(cover_row + 2 * k) = *J2;
    }
  };

  // All residuals of the Ceres layout (ResidualBlocks) at th with the current matches: the
  // priors as sqrt(weight) * offset, the image terms in fit pixels (their weights and Huber
  // scales are the blocks').
  void FillResiduals(const Eigen::VectorXd& th, const std::vector<int>& active, int rows,
                     Eigen::VectorXd* values, RowMajorMatrix* J) {
    const int A = static_cast<int>(active.size());
    const bool jac = J != nullptr;
    PrepareTransforms(th, active, jac);
    std::vector<Eigen::Vector3d> pts;
    std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> dpts;
    SkinModelPoints(jac, &pts, &dpts);
    values->setZero(rows);
    if (jac) J->setZero(rows, A);
    const int P = static_cast<int>(model_points.size()), nc = static_cast<int>(cams.size());
    std::vector<int> cover_row(nc);
    for (int c = 0, row = nc * P; c < nc; ++c)
      cover_row[c] = row, row += 2 * static_cast<int>(cams[c].contour.size());
    ParallelForPooled(nc, options.threads, [&](int c) {
      RowSink sink{values, J, c * P, cover_row[c]};
      CameraResiduals(cams[c], pts, dpts, jac, A, &sink);
    });
    int row = nc == 0 ? 0 : cover_row[nc - 1] + 2 * static_cast<int>(cams[nc - 1].contour.size());
    for (int a = 0; a < A; ++a, row += 2) {
      double w_prior, target, w_twist;
      PriorOf(active[a], &w_prior, &target, &w_twist);
      (*values)[row] = std::sqrt(w_prior) * (th[active[a]] - target);
      (*values)[row + 1] = std::sqrt(w_twist) * th[active[a]];
      if (jac) (*J)(row, a) = std::sqrt(w_prior), (*J)(row + 1, a) = std::sqrt(w_twist);
    }
    if (options.interpenetration_weight <= 0) return;
    std::vector<PointJacobian> djoints;
    const Eigen::MatrixX3d joints = PosedJoints(jac, A, &djoints);
    std::vector<double> overlap;
    std::vector<Eigen::RowVectorXd> overlap_rows;
    interpenetration.ProbeOverlaps(joints, jac ? &djoints : nullptr, &overlap, &overlap_rows);
    const double s = std::sqrt(options.interpenetration_weight);
    for (size_t k = 0; k < overlap.size(); ++k, ++row) {
      (*values)[row] = s * overlap[k];
      if (jac) J->row(row) = s * overlap_rows[k];
    }
  }
  // Per arm, the silhouette pixels of `cs` within the arm's reach (a disc around the projected
  // shoulder, radius the arm's length with the hand), and those the template (cs.model_mask at
  // the current transforms T) leaves more than 2 pixels away.
  void CountUncoveredNearArms(CameraState* cs) const {
    cv::Mat near_model;
    cv::dilate(cs->model_mask, near_model, cv::Mat(), cv::Point(-1, -1), 2);
    for (int arm = 0; arm < 2; ++arm) {
      const auto& chain = arm_chain[arm];
      Eigen::Vector3d p[3];
      for (int k = 0; k < 3; ++k) p[k] = T[chain[k]] * rest_joints.row(chain[k]).transpose();
      const double reach_m = (p[1] - p[0]).norm() + 1.4 * (p[2] - p[1]).norm();
      Eigen::Vector2d centre, edge;
      const Eigen::Vector3d side = cs->fast.R.transpose() * Eigen::Vector3d(reach_m, 0, 0);
      if (!cs->fast.Project(p[0], &centre) || !cs->fast.Project(p[0] + side, &edge)) continue;
      const double r = (edge - centre).norm();
      const cv::Rect box =
          cv::Rect(static_cast<int>(centre.x() - r), static_cast<int>(centre.y() - r),
                   static_cast<int>(2 * r) + 1, static_cast<int>(2 * r) + 1) &
          cv::Rect(0, 0, cs->mask_fit.cols, cs->mask_fit.rows);
      for (int y = box.y; y < box.y + box.height; ++y) {
        const uchar* sil = cs->mask_fit.ptr<uchar>(y);
        const uchar* mod = near_model.ptr<uchar>(y);
        for (int x = box.x; x < box.x + box.width; ++x) {
          if (!sil[x] ||
              (x - centre.x()) * (x - centre.x()) + (y - centre.y()) * (y - centre.y()) > r * r)
            continue;
          ++cs->arm_silhouette[arm];
          cs->arm_uncovered[arm] += mod[x] == 0;
        }
      }
    }
  }

  // Matches every image contour sample to the nearest template vertex on the projected outline.
  void UpdateMatches(const Eigen::VectorXd& th) {
    T = Transforms(th);
    const int nv = body.num_vertices();
    Eigen::MatrixX3d V(nv, 3);
    for (int i = 0; i < nv; ++i) V.row(i) = SkinVertex(i).transpose();
    ParallelForPooled(static_cast<int>(cams.size()), options.threads, [&](int c) {
      CameraState& cs = cams[c];
      cs.arm_silhouette = {0, 0};
      cs.arm_uncovered = {0, 0};
      if (!cs.valid) return;
      RasterizeSilhouette(cs.fit, V, body.mesh.F, RasterOptions(), &cs.model_mask);
      cv::Mat inner;
      cv::erode(cs.model_mask, inner, cv::Mat());
      std::vector<Eigen::Vector2d> opx;
      std::vector<int> oidx;
      Eigen::Vector2d px;
      for (int i = 0; i < nv; ++i) {
        if (!cs.fast.Project(V.row(i).transpose(), &px)) continue;
        const int x = static_cast<int>(std::lround(px.x())),
                  y = static_cast<int>(std::lround(px.y()));
        if (x < 0 || y < 0 || x >= inner.cols || y >= inner.rows || inner.at<uchar>(y, x) == 0)
          opx.push_back(px), oidx.push_back(i);
      }
      CountUncoveredNearArms(&cs);
      cs.match.assign(cs.contour.size(), -1);
      const double max_d2 = std::pow(60.0 * level_scale, 2);
      const NearestPointGrid outline(opx, 8.0 * level_scale);
      for (size_t k = 0; k < cs.contour.size(); ++k) {
        const int o = outline.Nearest(cs.contour[k], max_d2);
        cs.match[k] = o < 0 ? -1 : oidx[o];
      }
    });
    for (int arm = 0; arm < 2; ++arm) {
      double silhouette = 0, uncovered = 0;
      for (const CameraState& cs : cams)
        silhouette += cs.arm_silhouette[arm], uncovered += cs.arm_uncovered[arm];
      arm_uncovered_share[arm] = silhouette > 0 ? uncovered / silhouette : 0.0;
    }
  }

  // Fits the `active` DoFs of theta, at most `iterations` iterations, with the solver of the
  // options. Returns the iterations run; fills the costs (at the first and the last matches).
  int Solve(const std::vector<int>& active, int iterations, double* cost_begin, double* cost_end) {
    if (options.solver == TrackerOptions::Solver::kCeres)
      return SolveCeres(active, iterations, cost_begin, cost_end);
    return SolveHandRolled(active, iterations, cost_begin, cost_end);
  }

  // Ceres' Levenberg-Marquardt on the same residuals: the matches are re-found whenever Ceres
  // asks for Jacobians, the DoF limits are bounds.
  int SolveCeres(const std::vector<int>& active, int iterations, double* cost_begin,
                 double* cost_end) {
    const int nd = space.num_dofs();
    RefreshedProblem problem;
    problem.num_params = nd;
    problem.active = active;
    problem.lower.resize(nd);
    problem.upper.resize(nd);
    for (int d = 0; d < nd; ++d)
      problem.lower[d] = space.dofs()[d].lower, problem.upper[d] = space.dofs()[d].upper;
    problem.blocks = ResidualBlocks(static_cast<int>(active.size()));
    int rows = 0;
    for (const RefreshedBlock& b : problem.blocks) rows += b.size;
    problem.evaluate = [&](const double* x, bool refresh, Eigen::VectorXd* values,
                           RowMajorMatrix* J) {
      const Eigen::VectorXd th = Eigen::Map<const Eigen::VectorXd>(x, nd);
      if (refresh) UpdateMatches(th);
      FillResiduals(th, active, rows, values, J);
    };
    RefreshedSolveOptions solve_options;
    solve_options.max_iterations = iterations;
    const RefreshedSolveSummary s = SolveRefreshedProblem(problem, solve_options, &theta);
    if (cost_begin) *cost_begin = s.initial_cost;
    if (cost_end) *cost_end = s.final_cost;
    return s.iterations;
  }

  // The hand-rolled Levenberg-Marquardt over `active` DoFs (Marquardt's diagonal damping, the
  // step clamped to the DoF limits). Returns iterations run; fills costs.
  int SolveHandRolled(const std::vector<int>& active, int iterations, double* cost_begin,
                      double* cost_end) {
    double lambda = 1e-3;
    int it = 0;
    double cost = 0;
    Eigen::MatrixXd H;
    Eigen::VectorXd g;
    const int A = static_cast<int>(active.size());
    for (; it < iterations; ++it) {
      UpdateMatches(theta);
      cost = Evaluate(theta, active, true, &H, &g);
      if (it == 0 && cost_begin) *cost_begin = cost;
      bool improved = false;
      for (int attempt = 0; attempt < 5 && !improved; ++attempt) {
        Eigen::MatrixXd Hd = H;
        for (int a = 0; a < A; ++a) Hd(a, a) += lambda * H(a, a) + 1e-9;
        const Eigen::VectorXd delta = -Hd.ldlt().solve(g);
        if (!delta.allFinite()) {
          lambda *= 10;
          continue;
        }
        Eigen::VectorXd cand = theta;
        for (int a = 0; a < A; ++a) cand[active[a]] += delta[a];
        cand = space.Clamp(cand);
        const double c1 = Evaluate(cand, active, false, nullptr, nullptr);
        if (c1 < cost) {
          theta = cand;
          cost = c1;
          lambda = std::max(1e-6, lambda / 3);
          improved = true;
        } else {
          lambda *= 8;
        }
      }
      if (!improved) {
        ++it;
        break;
      }
    }
    if (cost_end) *cost_end = cost;
    return it;
  }

  // Silhouettes, distance transforms and contour samples of the valid cameras at 1/ds
  // resolution; switches the cameras' fit models and level_scale to that level.
  void PrepareLevel(const std::vector<cv::Mat>& masks, int ds) {
    level_scale = static_cast<double>(options.fit_downsample) / ds;
    const int contour_points = static_cast<int>(std::lround(options.contour_points * level_scale));
    ParallelForPooled(static_cast<int>(cams.size()), options.threads, [&](int c) {
      CameraState& cs = cams[c];
      cs.fit = Downsampled(cs.full, ds);
      cs.fast = FastCamera(cs.fit);
      if (!cs.valid) return;
      const cv::Mat& mk = masks[c];
      if (ds > 1) {
        cv::Mat small;
        cv::resize(mk, small, cv::Size(cs.fit.image_width, cs.fit.image_height), 0, 0,
                   cv::INTER_AREA);
        cv::threshold(small, cs.mask_fit, 127, 255, cv::THRESH_BINARY);
      } else {
        cv::threshold(mk, cs.mask_fit, 0, 255, cv::THRESH_BINARY);
      }
      // Distance transform and contours: over the whole image at the fit level; at a finer
      // level only around the silhouette (the coarse fit has brought the template there;
      // SampleDt extends the distance beyond the window's border).
      cv::Rect roi(0, 0, cs.mask_fit.cols, cs.mask_fit.rows);
      if (ds != options.fit_downsample) {
        const cv::Rect box = cv::boundingRect(cs.mask_fit);
        const int m = 8 * options.fit_downsample / ds + 8;
        roi &= cv::Rect(box.x - m, box.y - m, box.width + 2 * m, box.height + 2 * m);
      }
      cs.dt_origin = Eigen::Vector2d(roi.x, roi.y);
      cv::Mat inverse = 255 - cs.mask_fit(roi);
      cv::distanceTransform(inverse, cs.dt, cv::DIST_L2, cv::DIST_MASK_5);
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(cs.mask_fit(roi), contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE, roi.tl());
      size_t total = 0;
      for (const auto& ct : contours) total += ct.size();
      cs.contour.clear();
      cs.normal.clear();
      if (total > 0 && contour_points > 0) {
        const double step = std::max(1.0, static_cast<double>(total) / contour_points);
        double next = 0;
        size_t idx = 0;
        for (const auto& ct : contours) {
          const int n = static_cast<int>(ct.size());
          for (int i = 0; i < n; ++i, ++idx) {
            if (idx < next) continue;
            next += step;
            cs.contour.emplace_back(ct[i].x, ct[i].y);
            // Normal from the chord over +-2 contour pixels (any sign: residuals use it twice).
            const cv::Point& a = ct[(i + n - 2) % n];
            const cv::Point& b = ct[(i + 2) % n];
            Eigen::Vector2d nrm(-(b.y - a.y), b.x - a.x);
            cs.normal.push_back(nrm.norm() > 0 ? Eigen::Vector2d(nrm.normalized())
                                               : Eigen::Vector2d::Zero());
          }
        }
      }
    });
  }

  // Visual hull centroid (x, y) over the valid cameras' fit masks. False if empty.
  bool HullCentroid(Eigen::Vector2d* centroid) const {
    const double s = options.hull_voxel_m, e = options.hull_half_extent_m;
    int nvalid = 0;
    for (const CameraState& cs : cams) nvalid += cs.valid;
    const int need = std::max(1, std::min(nvalid, std::max(2, (nvalid + 1) / 2)));
    Eigen::Vector2d sum(0, 0);
    int count = 0;
    Eigen::Vector2d px;
    for (double x = -e + s / 2; x < e; x += s)
      for (double y = -e + s / 2; y < e; y += s)
        for (double z = s / 2; z < 2.5; z += s) {
          const Eigen::Vector3d X(x, y, z);
          int inside = 0;
          bool carved = false;
          for (const CameraState& cs : cams) {
            if (!cs.valid) continue;
            if (!cs.fast.Project(X, &px)) continue;
            const int u = static_cast<int>(std::lround(px.x())),
                      v = static_cast<int>(std::lround(px.y()));
            if (u < 0 || v < 0 || u >= cs.mask_fit.cols || v >= cs.mask_fit.rows) continue;
            if (cs.mask_fit.at<uchar>(v, u) == 0) {
              carved = true;
              break;
            }
            ++inside;
          }
          if (!carved && inside >= need) sum += Eigen::Vector2d(x, y), ++count;
        }
    if (count == 0) return false;
    *centroid = sum / count;
    return true;
  }

  // The pose mirrored limb by limb: the left and right arms (shoulders, elbows) and/or legs
  // (hips, knees, ankles) exchange their rotations, each mirrored across the body's sagittal
  // plane (x = 0 of the world-aligned rest frame: R' = M R M with M = diag(-1, 1, 1), i.e. the
  // rotation vector v' = -M v), expressed in the partner's basis; the torso stays.
  Eigen::VectorXd SwapSides(const Eigen::VectorXd& th, bool arms, bool legs) const {
    static const char* kArm[] = {"shoulder", "elbow", "wrist"};
    static const char* kLeg[] = {"hip", "knee", "ankle", "toe"};
    Eigen::VectorXd out = th;
    const Skeleton& sk = space.skeleton();
    const Eigen::Matrix3d minus_m = Eigen::Vector3d(1, -1, -1).asDiagonal();
    auto swap_joint = [&](const std::string& part) {
      const int l = sk.Find("left_" + part), r = sk.Find("right_" + part);
      if (l < 0 || r < 0) return;
      const Eigen::Vector3d vl = JointVector(th, l), vr = JointVector(th, r);
      SetJointVector(space.basis(r).transpose() * (minus_m * (space.basis(l) * vl)), r, &out);
      SetJointVector(space.basis(l).transpose() * (minus_m * (space.basis(r) * vr)), l, &out);
    };
    if (arms)
      for (const char* p : kArm) swap_joint(p);
    if (legs)
      for (const char* p : kLeg) swap_joint(p);
    return space.Clamp(out);
  }
  // A joint's rotation components (flex, swing, twist; 0 where disabled) and their inverse.
  Eigen::Vector3d JointVector(const Eigen::VectorXd& th, int joint) const {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (int d = 0; d < space.num_dofs(); ++d) {
      const PoseDof& dof = space.dofs()[d];
      if (dof.kind == PoseDof::Kind::kJointRotation && dof.joint == joint) v[dof.component] = th[d];
    }
    return v;
  }
  void SetJointVector(const Eigen::Vector3d& v, int joint, Eigen::VectorXd* th) const {
    for (int d = 0; d < space.num_dofs(); ++d) {
      const PoseDof& dof = space.dofs()[d];
      if (dof.kind == PoseDof::Kind::kJointRotation && dof.joint == joint)
        (*th)[d] = v[dof.component];
    }
  }

  // Fits all DoFs from `start` without the temporal prior at the fit level; returns iterations.
  int FitFrom(const Eigen::VectorXd& start) {
    const bool saved_temporal = use_temporal;
    use_temporal = false;
    theta = start;
    const int its = Solve(all_dofs, options.full_iterations + 2, nullptr, nullptr);
    use_temporal = saved_temporal;
    return its;
  }

  // Counts the cameras that fail with these IoUs (TrackerOptions::failure_iou): below
  // failure_iou, or with a full history below its median less failure_iou_drop instead.
  int Failures(const std::vector<double>& iou) const {
    int failures = 0;
    for (size_t c = 0; c < iou.size(); ++c) {
      if (!std::isfinite(iou[c])) continue;
      double level = options.failure_iou;
      if (c < iou_history.size() &&
          static_cast<int>(iou_history[c].size()) >= options.failure_window) {
        const std::deque<double>& h = iou_history[c];
        std::vector<double> sorted(h.begin(), h.end());
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        level = sorted[sorted.size() / 2] - options.failure_iou_drop;
      }
      failures += iou[c] < level;
    }
    return failures;
  }
  // Appends a frame's IoUs to the per-camera histories (the last failure_window kept).
  void RecordIoU(const std::vector<double>& iou) {
    iou_history.resize(iou.size());
    for (size_t c = 0; c < iou.size(); ++c) {
      if (!std::isfinite(iou[c])) continue;
      iou_history[c].push_back(iou[c]);
      while (static_cast<int>(iou_history[c].size()) > options.failure_window)
        iou_history[c].pop_front();
    }
  }

  // After a failed frame (the tracked pose in theta): fits from the other starts in turn (the
  // previous frame's pose, the limbs swapped, the visual hull), stopping at the first whose fit
  // fails in fewer than `need` cameras, and keeps the best mean IoU. `measure` fills per-camera
  // IoUs of theta.
  template <typename Measure>
  void Recover(const std::vector<cv::Mat>& masks, const Eigen::VectorXd& previous, bool refined,
               int need, const Measure& measure, TrackFrameSummary* summary) {
    if (refined) PrepareLevel(masks, options.fit_downsample);
    const Eigen::VectorXd tracked = theta;
    Eigen::VectorXd best = tracked;
    std::vector<double> best_iou = summary->iou;
    double best_mean = summary->MeanIoU();
    std::string best_name = "tracked";
    auto consider = [&](const std::string& name) {
      std::vector<double> iou;
      measure(&iou);
      TrackFrameSummary probe;
      probe.iou = iou;
      const double mean = probe.MeanIoU();
      if (mean > best_mean) best = theta, best_iou = iou, best_mean = mean, best_name = name;
      return Failures(best_iou) < need;
    };
    bool done = false;
    if (options.recovery_hypotheses) {
      const std::pair<const char*, Eigen::VectorXd> starts[] = {
          {"previous pose", previous},
          {"swap arms", SwapSides(tracked, true, false)},
          {"swap legs", SwapSides(tracked, false, true)},
          {"swap arms and legs", SwapSides(tracked, true, true)}};
      for (const auto& [name, start] : starts) {
        summary->iterations += FitFrom(start);
        if ((done = consider(name))) break;
      }
    }
    if (!done) {
      double c0, c1;
      summary->iterations += Initialize(&c0, &c1);
      consider("visual hull");
    }
    theta = best;
    summary->recovery = best_name;
    if (best_name == "tracked") return;
    summary->iou = best_iou;
    summary->termination = best_name == "visual hull" ? TrackTermination::kReinitialized
                                                      : TrackTermination::kRecovered;
  }

  // The arms' joint chains, their DoFs and the sign of the swing that lowers each arm.
  void PrepareArms() {
    const Skeleton& sk = body.skeleton;
    const char* sides[2] = {"left_", "right_"};
    for (int arm = 0; arm < 2; ++arm) {
      const std::string side = sides[arm];
      const int shoulder = sk.Find(side + "shoulder"), elbow = sk.Find(side + "elbow"),
                wrist = sk.Find(side + "wrist");
      arm_chain[arm] = {shoulder, elbow, wrist};
      arm_dofs[arm].clear();
      int swing = -1;
      for (int d = 0; d < space.num_dofs(); ++d) {
        const PoseDof& dof = space.dofs()[d];
        if (dof.kind != PoseDof::Kind::kJointRotation) continue;
        if (dof.joint == shoulder || dof.joint == elbow) arm_dofs[arm].push_back(d);
        if (dof.joint == shoulder && dof.component == 1) swing = d;
      }
      if (swing < 0 || wrist < 0) continue;
      Eigen::VectorXd th = space.Zero();
      th[swing] = 0.5;
      const double z_plus = JointPositions(sk, space.ToPose(th))(wrist, 2);
      th[swing] = -0.5;
      const double z_minus = JointPositions(sk, space.ToPose(th))(wrist, 2);
      lowering_swing[arm] = z_plus < z_minus ? 1.0 : -1.0;
    }
  }

  // Cost at th with fresh correspondences, without the temporal prior.
  double FreshCost(const Eigen::VectorXd& th) {
    const bool saved = use_temporal;
    use_temporal = false;
    UpdateMatches(th);
    const double cost = Evaluate(th, all_dofs, false, nullptr, nullptr);
    use_temporal = saved;
    return cost;
  }

  // The arm's shoulder (flex, lowering swing) and elbow flex of a canonical start, degrees.
  Eigen::VectorXd WithArmStart(const Eigen::VectorXd& th, int arm, double flex_deg,
                               double lower_deg, double elbow_deg) const {
    Eigen::VectorXd out = th;
    const std::vector<int>& dofs = arm_dofs[arm];
    for (int d : dofs) out[d] = 0;
    const PoseDof* shoulder_joint = &space.dofs()[dofs[0]];
    for (int d : dofs) {
      const PoseDof& dof = space.dofs()[d];
      const bool shoulder = dof.joint == shoulder_joint->joint;
      if (shoulder && dof.component == 0) out[d] = flex_deg * M_PI / 180;
      if (shoulder && dof.component == 1) out[d] = lowering_swing[arm] * lower_deg * M_PI / 180;
      if (!shoulder && dof.component == 0) out[d] = elbow_deg * M_PI / 180;
    }
    return space.Clamp(out);
  }

  // Refits the arms in `arms` from canonical starts (every combination when both: an arm
  // reaching across the body to the other hand's place is only undone by moving both) over
  // their DoFs, and keeps the lowest fresh cost, the current pose included. Returns iterations.
  int RetryArms(const std::vector<int>& arms) {
    // Shoulder flex, lowering swing and elbow flex (degrees): hanging, forward, back, out (the
    // template's A-pose), raised, and hanging with the forearm forward or half bent.
    static const double kStarts[][3] = {{0, 45, 10},  {45, 40, 30},  {-40, 40, 10}, {0, 0, 0},
                                        {90, 10, 30}, {-10, 45, 90}, {-30, 45, 50}};
    constexpr int kNumStarts = 7;
    const bool saved = use_temporal;
    use_temporal = false;
    const Eigen::VectorXd current = theta;
    Eigen::VectorXd best = current;
    double best_cost = FreshCost(current);
    std::vector<int> dofs;
    for (int arm : arms) dofs.insert(dofs.end(), arm_dofs[arm].begin(), arm_dofs[arm].end());
    int combinations = 1;
    for (size_t k = 0; k < arms.size(); ++k) combinations *= kNumStarts;
    int its = 0;
    for (int combo = 0; combo < combinations; ++combo) {
      theta = current;
      for (size_t k = 0, code = combo; k < arms.size(); ++k, code /= kNumStarts) {
        const double* st = kStarts[code % kNumStarts];
        theta = WithArmStart(theta, arms[k], st[0], st[1], st[2]);
      }
      its += Solve(dofs, 3, nullptr, nullptr);
      const double c = FreshCost(theta);
      if (c < best_cost) best_cost = c, best = theta;
    }
    theta = best;
    use_temporal = saved;
    return its;
  }

  // After a frame's fit: refits every arm hidden in the rest of the body (its outline share
  // at the last correspondences below options.hidden_arm_share). Returns iterations.
  int RetryHiddenArms(TrackFrameSummary* summary) {
    if (options.hidden_arm_share <= 0) return 0;
    int its = 0;
    bool retried = false;
    for (int arm = 0; arm < 2; ++arm) {
      if (arm_uncovered_share[arm] <= options.hidden_arm_share) continue;
      its += RetryArms({arm});
      retried = true;
      summary->hidden_arms.push_back(arm == 0 ? "left arm" : "right arm");
    }
    if (retried) its += Solve(all_dofs, 2, nullptr, nullptr);
    return its;
  }

  struct HeadingFit {
    double cost;
    Eigen::VectorXd theta;
  };
  // The heading search: from each of options.heading_steps headings about the hull centroid
  // `c` (world x, y, m), a fit of the torso and then of all DoFs; sorted by cost, lowest first.
  // A torso-only fit cannot rank the headings when the legs are in a stride: on a walk its
  // costs were within 20% of each other and the lowest was 90 degrees off, while the full fits
  // differed 3x. `cost_begin` gets the first heading's cost before its fit.
  std::vector<HeadingFit> FitHeadings(const Eigen::Vector2d& c, double* cost_begin, int* its) {
    const int ix = space.Find("root_tx"), iy = space.Find("root_ty"), irz = space.Find("root_rz");
    std::vector<HeadingFit> fits;
    for (int h = 0; h < options.heading_steps; ++h) {
      theta = space.Zero();
      theta[ix] = c.x() - rest_root.x();
      theta[iy] = c.y() - rest_root.y();
      theta[irz] = std::remainder(2 * M_PI * h / options.heading_steps, 2 * M_PI);
      double c0, c1;
      *its += Solve(torso_dofs, std::max(3, options.torso_iterations + 1), &c0, &c1);
      if (h == 0 && cost_begin) *cost_begin = c0;
      *its += Solve(all_dofs, options.full_iterations, nullptr, &c1);
      fits.push_back({c1, theta});
    }
    std::sort(fits.begin(), fits.end(),
              [](const HeadingFit& a, const HeadingFit& b) { return a.cost < b.cost; });
    return fits;
  }

  // Initialization: hull centroid + heading search + full fit. Returns iterations.
  int Initialize(double* cost_begin, double* cost_end) {
    Eigen::Vector2d c;
    if (!HullCentroid(&c)) c = rest_root.head<2>();
    const bool saved_temporal = use_temporal;
    use_temporal = false;
    int its = 0;
    const int irz = space.Find("root_rz");
    const std::vector<HeadingFit> headings = FitHeadings(c, cost_begin, &its);
    // Silhouettes barely tell front from back: the best heading and the best one facing the
    // other way (more than 90 degrees from it) both go on (the knees and elbows bend one way
    // only, so the full fit can tell them apart).
    std::vector<Eigen::VectorXd> best_two = {headings[0].theta};
    for (const HeadingFit& h : headings)
      if (std::abs(std::remainder(h.theta[irz] - headings[0].theta[irz], 2 * M_PI)) > M_PI / 2) {
        best_two.push_back(h.theta);
        break;
      }
    double final_cost = std::numeric_limits<double>::infinity();
    Eigen::VectorXd final_theta = best_two[0];
    // Each heading as fitted and with both arms hanging (people mostly stand with their arms
    // down; an arm started far from its place can settle crossed over to the other side, the
    // chest twisted to suit it).
    // And with the legs swapped: a fit from straight legs can settle with the stride mirrored
    // (the back leg forward), which the silhouettes only undo from the other side.
    std::vector<Eigen::VectorXd> starts;
    for (const Eigen::VectorXd& heading : best_two) {
      starts.push_back(heading);
      starts.push_back(SwapSides(heading, false, true));
      if (options.hidden_arm_share > 0)
        starts.push_back(WithArmStart(WithArmStart(heading, 0, 0, 45, 10), 1, 0, 45, 10));
    }
    for (const Eigen::VectorXd& start : starts) {
      theta = start;
      double c0, c1;
      its += Solve(all_dofs, options.full_iterations + 4, &c0, &c1);
      if (c1 < final_cost) final_cost = c1, final_theta = theta;
    }
    theta = final_theta;
    if (options.hidden_arm_share > 0) {
      its += RetryArms({0, 1});
      its += Solve(all_dofs, options.full_iterations, nullptr, &final_cost);
    }
    if (cost_end) *cost_end = final_cost;
    use_temporal = saved_temporal;
    return its;
  }
};

PoseTracker::PoseTracker(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                         const TrackerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  body.Check();
  if (cameras.empty()) throw std::invalid_argument("PoseTracker: no cameras");
  Impl& m = *impl_;
  m.options = options;
  m.body = body;
  m.space = PoseSpace::Standard(body.skeleton);
  for (const Camera& c : cameras) {
    c.Check();
    CameraState cs;
    cs.full = c;
    cs.fit = Downsampled(c, options.fit_downsample);
    cs.fast = FastCamera(cs.fit);
    m.cams.push_back(std::move(cs));
  }
  const int nv = body.num_vertices();
  m.inf_joint.resize(nv);
  m.inf_weight.resize(nv);
  for (int i = 0; i < nv; ++i)
    for (int k = 0; k < 4; ++k) {
      m.inf_joint[i][k] = body.weight_joints(i, k);
      m.inf_weight[i][k] = body.weights(i, k);
    }
  const int stride = std::max(1, nv / options.model_points);
  for (int i = 0; i < nv; i += stride) m.model_points.push_back(i);
  const int nd = m.space.num_dofs();
  m.dof_is_rotation.resize(nd);
  m.dof_is_twist.resize(nd);
  const int spine = body.skeleton.Find("spine"), chest = body.skeleton.Find("chest");
  for (int d = 0; d < nd; ++d) {
    const PoseDof& dof = m.space.dofs()[d];
    m.dof_is_rotation[d] = dof.kind != PoseDof::Kind::kRootTranslation;
    m.dof_is_twist[d] = dof.kind == PoseDof::Kind::kJointRotation && dof.component == 2;
    m.all_dofs.push_back(d);
    if (dof.kind != PoseDof::Kind::kJointRotation || dof.joint == spine || dof.joint == chest)
      m.torso_dofs.push_back(d);
  }
  m.theta = m.space.Zero();
  m.theta_prev = m.theta;
  m.theta_pred = m.theta;
  m.rest_joints = body.skeleton.RestPositions();
  m.PrepareArms();
  m.rest_root = m.rest_joints.row(0).transpose();
  if (options.interpenetration_weight > 0)
    m.interpenetration = InterpenetrationModel::FromTemplate(body);
}

PoseTracker::~PoseTracker() = default;

void PoseTracker::SetPose(const Eigen::VectorXd& params) {
  if (params.size() != impl_->space.num_dofs())
    throw std::invalid_argument("PoseTracker::SetPose: wrong number of parameters");
  impl_->theta = impl_->space.Clamp(params);
  impl_->initialized = true;
  impl_->have_prev = false;
}

void PoseTracker::Reset() {
  impl_->initialized = false;
  impl_->have_prev = false;
  impl_->iou_history.clear();
}

TrackerState PoseTracker::State() const {
  const Impl& m = *impl_;
  TrackerState state;
  state.params = m.theta;
  state.has_previous = m.have_prev;
  if (m.have_prev) state.previous_params = m.theta_prev;
  for (const std::deque<double>& h : m.iou_history)
    state.iou_history.emplace_back(h.begin(), h.end());
  return state;
}

void PoseTracker::SetState(const TrackerState& state) {
  Impl& m = *impl_;
  const int nd = m.space.num_dofs();
  if (state.params.size() != nd || (state.has_previous && state.previous_params.size() != nd))
    throw std::invalid_argument("PoseTracker::SetState: wrong number of parameters");
  if (state.iou_history.size() > m.cams.size())
    throw std::invalid_argument("PoseTracker::SetState: more IoU histories than cameras");
  m.theta = m.space.Clamp(state.params);
  m.initialized = true;
  m.have_prev = state.has_previous;
  if (state.has_previous) m.theta_prev = state.previous_params;
  m.iou_history.clear();
  for (const std::vector<double>& h : state.iou_history)
    m.iou_history.emplace_back(h.begin(), h.end());
}

const PoseSpace& PoseTracker::space() const { return impl_->space; }
const Eigen::VectorXd& PoseTracker::params() const { return impl_->theta; }
Pose PoseTracker::pose() const { return impl_->space.ToPose(impl_->theta); }
const SkinnedMesh& PoseTracker::body() const { return impl_->body; }
Eigen::MatrixX3d PoseTracker::Vertices() const { return SkinVertices(impl_->body, pose()); }
Eigen::MatrixX3d PoseTracker::Joints() const {
  return JointPositions(impl_->body.skeleton, pose());
}

TrackFrameSummary PoseTracker::Track(const std::vector<cv::Mat>& masks) {
  Impl& m = *impl_;
  if (masks.size() != m.cams.size())
    throw std::invalid_argument("PoseTracker::Track: need one mask per camera");
  TrackFrameSummary summary;
  const auto t0 = Clock::now();
  int nvalid = 0;
  for (size_t c = 0; c < m.cams.size(); ++c) {
    CameraState& cs = m.cams[c];
    cs.valid = false;
    const cv::Mat& mk = masks[c];
    if (mk.empty()) {
      summary.skipped.push_back(cs.full.name + ": missing frame");
      continue;
    }
    if (mk.type() != CV_8U || mk.cols != cs.full.image_width || mk.rows != cs.full.image_height)
      throw std::invalid_argument("PoseTracker::Track: mask of " + cs.full.name +
                                  " must be CV_8U of the camera's size");
    if (cv::countNonZero(mk) == 0) {
      summary.skipped.push_back(cs.full.name + ": empty silhouette");
      continue;
    }
    cs.valid = true;
    ++nvalid;
  }
  m.PrepareLevel(masks, m.options.fit_downsample);
  const auto t1 = Clock::now();
  summary.silhouette_seconds = Seconds(t0, t1);
  summary.iou.assign(m.cams.size(), kNaN);
  if (nvalid == 0) {
    summary.termination = TrackTermination::kNoSilhouettes;
    return summary;
  }
  const Eigen::VectorXd theta_before = m.theta;
  bool refined = false;  // the cameras are at full resolution (PrepareLevel(masks, 1))
  if (!m.initialized) {
    summary.iterations = m.Initialize(&summary.initial_cost, &summary.final_cost);
    summary.termination = TrackTermination::kInitialized;
    m.initialized = true;
    m.have_prev = false;
  } else {
    if (m.have_prev) {
      m.theta_pred = m.theta + m.options.prediction_damping * (m.theta - m.theta_prev);
    } else {
      m.theta_pred = m.theta;
    }
    m.theta = m.space.Clamp(m.theta_pred);
    m.use_temporal = true;
    double c0 = 0, c1 = 0, c2 = 0;
    if (m.options.torso_iterations > 0)
      summary.iterations += m.Solve(m.torso_dofs, m.options.torso_iterations, &c0, &c1);
    summary.iterations += m.Solve(m.all_dofs, m.options.full_iterations,
                                  m.options.torso_iterations > 0 ? nullptr : &c0, &c2);
    summary.iterations += m.RetryHiddenArms(&summary);
    if (m.options.refine_iterations > 0 && m.options.fit_downsample > 1) {
      // Final iterations at full resolution: the half-resolution masks quantize the boundary
      // to two pixels, which costs IoU along the whole outline.
      m.PrepareLevel(masks, 1);
      summary.iterations += m.Solve(m.all_dofs, m.options.refine_iterations, nullptr, &c2);
      refined = true;
    }
    summary.initial_cost = c0;
    summary.final_cost = c2;
    summary.termination = TrackTermination::kTracked;
  }
  const auto t2 = Clock::now();
  summary.fit_seconds = Seconds(t1, t2);
  auto measure = [&](std::vector<double>* iou) {
    const Eigen::MatrixX3d V = Vertices();
    iou->assign(m.cams.size(), kNaN);
    ParallelForPooled(static_cast<int>(m.cams.size()), m.options.threads, [&](int c) {
      if (m.cams[c].valid) (*iou)[c] = SilhouetteIoU(m.cams[c].full, V, m.body.mesh.F, masks[c]);
    });
  };
  if (m.options.measure_iou) {
    measure(&summary.iou);
    const int need = std::min(m.options.failure_cameras, nvalid);
    if (m.Failures(summary.iou) >= need && summary.termination == TrackTermination::kTracked) {
      const auto tr0 = Clock::now();
      m.Recover(masks, theta_before, refined, need, measure, &summary);
      summary.recovery_seconds = Seconds(tr0, Clock::now());
    }
    m.RecordIoU(summary.iou);
  }
  summary.iou_seconds = Seconds(t2, Clock::now());
  // Velocity for the next prediction: none across an (re-)initialization.
  m.theta_prev = summary.termination == TrackTermination::kTracked ? theta_before : m.theta;
  m.have_prev = true;
  return summary;
}

void RefitPoses(const SkinnedMesh& shaped, const std::vector<Camera>& cameras,
                const std::vector<std::vector<cv::Mat>>& masks,
                const TrackerOptions& tracker_options, std::vector<Eigen::VectorXd>* poses) {
  TrackerOptions to = tracker_options;
  to.measure_iou = false;
  PoseTracker tracker(shaped, cameras, to);
  for (size_t f = 0; f < masks.size(); ++f) {
    tracker.SetPose((*poses)[f]);
    const TrackFrameSummary s = tracker.Track(masks[f]);
    if (s.IsSolutionUsable()) (*poses)[f] = tracker.params();
  }
}

}  // namespace mvcap
