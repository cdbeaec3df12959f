#include "calibration/uncertainty.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>

namespace mvcap {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string Fmt(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

// The map from a block's tangent coordinates to its ambient ones (ambient x tangent): the
// manifold's Plus Jacobian, identity without one.
Eigen::MatrixXd Lift(const ceres::Problem& problem, const double* block) {
  const int ambient = problem.ParameterBlockSize(block);
  const int tangent = problem.ParameterBlockTangentSize(block);
  const ceres::Manifold* m = problem.GetManifold(block);
  if (!m) return Eigen::MatrixXd::Identity(ambient, tangent);
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> j(ambient, tangent);
  m->PlusJacobian(block, j.data());
  return j;
}

// theta of a camera, perturbed: the intrinsics and translation add, the rotation goes through
// the QuaternionManifold's Plus (the same tangent as the covariance).
Camera Perturbed(const Camera& camera, const Eigen::VectorXd& delta) {
  const int nd = static_cast<int>(camera.dist.size());
  Camera c = camera;
  c.K(0, 0) += delta[0];
  c.K(1, 1) += delta[1];
  c.K(0, 2) += delta[2];
  c.K(1, 2) += delta[3];
  for (int k = 0; k < nd; ++k) c.dist[k] += delta[4 + k];
  const Eigen::Quaterniond q = camera.cam_from_world.rotation;
  const double qa[4] = {q.w(), q.x(), q.y(), q.z()};
  const double d[3] = {delta[4 + nd], delta[5 + nd], delta[6 + nd]};
  double qb[4];
  ceres::QuaternionManifold().Plus(qa, d, qb);
  c.cam_from_world.rotation = Eigen::Quaterniond(qb[0], qb[1], qb[2], qb[3]).normalized();
  c.cam_from_world.translation += delta.segment<3>(7 + nd);
  return c;
}

// Central-difference Jacobian of f(theta) (m outputs) at delta = 0, with per-coordinate steps.
template <typename F>
Eigen::MatrixXd NumericJacobian(const F& f, int m, const Eigen::VectorXd& steps) {
  Eigen::MatrixXd j(m, steps.size());
  for (int k = 0; k < steps.size(); ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(steps.size());
    d[k] = steps[k];
    const Eigen::VectorXd plus = f(d);
    d[k] = -steps[k];
    const Eigen::VectorXd minus = f(d);
    j.col(k) = (plus - minus) / (2 * steps[k]);
  }
  return j;
}

Eigen::VectorXd Steps(const Camera& camera) {
  const int nd = static_cast<int>(camera.dist.size());
  Eigen::VectorXd s = Eigen::VectorXd::Constant(CameraThetaSize(nd), 1e-6);
  s.head<4>().setConstant(1e-3);  // px
  s.segment(4, nd).setConstant(1e-6);
  s.segment<3>(4 + nd).setConstant(1e-6);  // rad
  s.segment<3>(7 + nd).setConstant(1e-6);  // m
  return s;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The projection-uncertainty map: per cell centre, a point at the working distance on its ray,
// fixed in the gauge frame, projected by the perturbed camera.
void ProjectionMap(const Camera& camera, const Eigen::MatrixXd& cov, const Eigen::VectorXd& steps,
                   double depth_m, int cols, CameraUncertainty* u) {
  u->map_cols = cols;
  u->map_rows =
      std::max(1, static_cast<int>(std::lround(cols * static_cast<double>(camera.image_height) /
                                               camera.image_width)));
  u->projection_std_px.assign(static_cast<size_t>(u->map_cols) * u->map_rows, 0.0);
  const Eigen::MatrixXd cov_theta = cov.topLeftCorner(cov.rows() - 1, cov.cols() - 1);
  for (int r = 0; r < u->map_rows; ++r)
    for (int c = 0; c < u->map_cols; ++c) {
      const Eigen::Vector2d px((c + 0.5) * camera.image_width / u->map_cols - 0.5,
                               (r + 0.5) * camera.image_height / u->map_rows - 0.5);
      const Eigen::Vector3d ray = camera.RayInCam(px);
      // Where the distortion model folds over (strong k1 in the image corners) the ray does not
      // project back to its pixel: no value there.
      const auto back = camera.ProjectFromCam(ray);
      double& value = u->projection_std_px[static_cast<size_t>(r) * u->map_cols + c];
      if (!back || (*back - px).norm() > 0.1) {
        value = NAN;
        continue;
      }
      const Eigen::Vector3d x_in_world =
          camera.cam_from_world.Inverse() * Eigen::Vector3d(ray * (depth_m / ray.z()));
      const auto project = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        Eigen::VectorXd full = Eigen::VectorXd::Zero(cov.rows());
        full.head(d.size()) = d;
        const auto p = Perturbed(camera, full).Project(x_in_world);
        return p ? Eigen::VectorXd(*p) : Eigen::VectorXd::Constant(2, NAN);
      };
      const Eigen::MatrixXd j = NumericJacobian(project, 2, steps.head(cov_theta.rows()));
      const Eigen::Matrix2d s = j * cov_theta * j.transpose();
      const double worst =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(s).eigenvalues().maxCoeff();
      value = std::isfinite(worst) ? std::sqrt(std::max(worst, 0.0)) : NAN;
    }
  std::vector<double> valid;
  for (double v : u->projection_std_px)
    if (std::isfinite(v)) valid.push_back(v);
  u->projection_std_median_px = Median(valid);
  u->projection_std_max_px = valid.empty() ? 0 : *std::max_element(valid.begin(), valid.end());
}

}  // namespace

void UncertaintyOptions::Check() const {
  if (!(max_focal_std_percent > 0))
    throw std::invalid_argument("UncertaintyOptions: max_focal_std_percent must be > 0");
  if (!(min_coverage >= 0 && min_coverage <= 1))
    throw std::invalid_argument("UncertaintyOptions: min_coverage must be in [0, 1]");
  if (!(min_median_tilt_deg >= 0 && min_median_tilt_deg < 90))
    throw std::invalid_argument("UncertaintyOptions: min_median_tilt_deg must be in [0, 90)");
  if (map_columns < 1) throw std::invalid_argument("UncertaintyOptions: map_columns must be >= 1");
}

namespace {

// The inverse of a symmetric positive semi-definite matrix over its well-determined directions.
Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& a) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (a + a.transpose()));
  const double top = es.eigenvalues().maxCoeff();
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(a.rows());
  for (int k = 0; k < a.rows(); ++k)
    if (es.eigenvalues()[k] > 1e-12 * top) inv[k] = 1 / es.eigenvalues()[k];
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

// L with a = L L^T for a symmetric positive semi-definite a: its Cholesky factor, or from its
// eigen-decomposition when it is singular.
Eigen::MatrixXd SquareRoot(const Eigen::MatrixXd& a) {
  const Eigen::LLT<Eigen::MatrixXd> llt(a);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (a + a.transpose()));
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal();
}

// The blocks of the full inverse A^-1 that a cluster needs, the eliminated groups' columns
// expressed through the Schur complement's inverse S^-1: A^-1_kk = S^-1, A^-1_kg = -S^-1 B_g,
// A^-1_gg = A_gg^-1 + B_g^T S^-1 B_g, with the gain B_g = A_kg A_gg^-1.
struct InverseBlocks {
  Eigen::MatrixXd kk;
  std::vector<Eigen::MatrixXd> gain, kg, gg;
};

InverseBlocks MakeInverseBlocks(const Eigen::MatrixXd& cov,
                                const std::vector<Eigen::MatrixXd>& a_gg,
                                const std::vector<Eigen::MatrixXd>& a_kg) {
  InverseBlocks inv;
  inv.kk = cov;
  for (size_t g = 0; g < a_gg.size(); ++g) {
    const Eigen::MatrixXd a_gg_inv = PseudoInverse(a_gg[g]);
    inv.gain.push_back(a_kg[g] * a_gg_inv);
    inv.kg.push_back(-cov * inv.gain.back());
    inv.gg.push_back(a_gg_inv - inv.gain.back().transpose() * inv.kg.back());
  }
  return inv;
}

// How far one cluster's residuals (rows [begin, end) of the Jacobian) move the kept parameters:
// h = (A^-1 J_c^T e_c) restricted to the kept columns. Plain sandwich: e_c = r_c. Corrected:
// e_c = (I - H_cc)^-p r_c with H_cc = J_c A^-1 J_c^T, p = 1/2 (unbiased for independent errors)
// or 1 (leave-one-cluster-out, the jackknife of a linear problem), since the fitted residuals of
// a cluster are shrunk by what the cluster's own data pulled the fit towards. The correction is
// capped where the cluster alone fixes a direction (leverage near 1): each direction's
// (1 - leverage) is floored at kMinResidualFreedom.
Eigen::VectorXd ClusterShift(const ceres::CRSMatrix& crs, const std::vector<double>& residuals,
                             int begin, int end, int kept,
                             const std::vector<std::pair<int, int>>& groups,
                             const std::vector<int>& group_of, const InverseBlocks& inv,
                             ClusterCorrection correction) {
  constexpr double kMinResidualFreedom = 0.1;
  // The cluster's columns: kept ones, then those of (at most) one eliminated group.
  std::vector<int> cols;
  int group = -1;
  bool one_group = true;
  for (int r = begin; r < end; ++r)
    for (int i = crs.rows[r]; i < crs.rows[r + 1]; ++i) {
      const int c = crs.cols[i];
      cols.push_back(c);
      if (c >= kept) {
        if (group >= 0 && group_of[c] != group) one_group = false;
        group = group_of[c];
      }
    }
  std::sort(cols.begin(), cols.end());
  cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
  std::map<int, int> local;
  for (size_t k = 0; k < cols.size(); ++k) local[cols[k]] = static_cast<int>(k);
  const int n = static_cast<int>(cols.size()), m = end - begin;
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(m, n);
  Eigen::VectorXd r(m);
  for (int row = begin; row < end; ++row) {
    r[row - begin] = residuals[row];
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i)
      j(row - begin, local[crs.cols[i]]) = crs.values[i];
  }
  // The cluster's block of A^-1 over its columns.
  Eigen::MatrixXd a_inv(n, n);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const int ca = cols[a], cb = cols[b];
      if (ca < kept && cb < kept) {
        a_inv(a, b) = inv.kk(ca, cb);
      } else if (ca < kept) {
        a_inv(a, b) = inv.kg[group_of[cb]](ca, cb - groups[group_of[cb]].first);
      } else if (cb < kept) {
        a_inv(a, b) = inv.kg[group_of[ca]](cb, ca - groups[group_of[ca]].first);
      } else {
        const int g = group_of[ca];
        a_inv(a, b) =
            group_of[cb] == g ? inv.gg[g](ca - groups[g].first, cb - groups[g].first) : 0.0;
      }
    }
  Eigen::VectorXd e = r;
  if (correction != ClusterCorrection::kNone && one_group) {
    // With Z = J_c L (A^-1 = L L^T) and Z^T Z = V D V^T: (I - Z Z^T)^-p r =
    // r + Z V diag(((1 - d)^-p - 1) / d) V^T Z^T r; only cluster-column-sized matrices are
    // factored.
    const Eigen::MatrixXd l = SquareRoot(a_inv);
    const Eigen::MatrixXd jtj = j.transpose() * j;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> sz(l.transpose() * jtj * l);
    const double power = correction == ClusterCorrection::kUnbiased ? 0.5 : 1.0;
    Eigen::VectorXd gain(sz.eigenvalues().size());
    for (int k = 0; k < gain.size(); ++k) {
      const double d = std::clamp(sz.eigenvalues()[k], 0.0, 1 - kMinResidualFreedom);
      // ((1 - d)^-p - 1) / d, and its limit p as d -> 0.
      gain[k] = d > 1e-12 ? (std::pow(1 - d, -power) - 1) / d : power;
    }
    const Eigen::VectorXd zr =
        sz.eigenvectors().transpose() * (l.transpose() * (j.transpose() * r));
    e += j * (l * (sz.eigenvectors() * (zr.array() * gain.array()).matrix()));
  }
  // Kept rows of A^-1 J_c^T e.
  const Eigen::VectorXd g = j.transpose() * e;
  Eigen::VectorXd h = Eigen::VectorXd::Zero(kept);
  for (int a = 0; a < n; ++a) {
    const int ca = cols[a];
    if (ca < kept) {
      h += inv.kk.col(ca) * g[a];
    } else {
      const int gi = group_of[ca];
      h += inv.kg[gi].col(ca - groups[gi].first) * g[a];
    }
  }
  return h;
}

// A parameter block the covariance covers: in the problem and not held constant.
bool IsFreeBlock(const ceres::Problem& problem, const double* b) {
  return b && problem.HasParameterBlock(b) && !problem.IsParameterBlockConstant(b);
}

// The Jacobian's layout: kept columns (cameras, globals) first, then the eliminated groups,
// each contiguous; residual rows grouped by cluster.
struct JacobianLayout {
  ceres::Problem::EvaluateOptions eopt;     // the blocks evaluated, in column and row order
  std::map<const double*, int> first_col;   // each free block's first tangent column
  int total = 0;                            // columns
  int kept = 0;                             // kept columns
  std::vector<std::pair<int, int>> groups;  // eliminated: first column, size
  std::vector<int> cluster_end;             // row after each cluster's last
};

// Columns of the free blocks (kept blocks first, then each eliminated group contiguous);
// blocks left out of the evaluation are held constant by it.
void LayOutColumns(const ceres::Problem& problem, const CovarianceBlocks& blocks,
                   JacobianLayout* layout) {
  int& total = layout->total;
  const auto add = [&](double* b) {
    if (!IsFreeBlock(problem, b) || layout->first_col.count(b)) return;
    layout->first_col[b] = total;
    total += problem.ParameterBlockTangentSize(b);
    layout->eopt.parameter_blocks.push_back(b);
  };
  for (const CameraParameterBlocks& c : blocks.cameras)
    for (double* b : {c.intr, c.num_dist > 0 ? c.dist : nullptr, c.q, c.t, c.time_offset}) add(b);
  for (double* b : blocks.global) add(b);
  layout->kept = total;
  for (const std::vector<double*>& g : blocks.local) {
    const int start = total;
    for (double* b : g) add(b);
    if (total > start) layout->groups.emplace_back(start, total - start);
  }
}

// Residual blocks grouped by local group (a board pose's frame), then the rest (priors, one
// cluster each), so that each cluster's rows are contiguous.
void LayOutClusterRows(const ceres::Problem& problem, const CovarianceBlocks& blocks,
                       JacobianLayout* layout) {
  std::set<ceres::ResidualBlockId> seen;
  int rows = 0;
  std::vector<int>& cluster_end = layout->cluster_end;
  const auto add_residuals = [&](const std::vector<ceres::ResidualBlockId>& ids, bool one_cluster) {
    for (ceres::ResidualBlockId id : ids) {
      if (!seen.insert(id).second) continue;
      layout->eopt.residual_blocks.push_back(id);
      rows += problem.GetCostFunctionForResidualBlock(id)->num_residuals();
      if (!one_cluster) cluster_end.push_back(rows);
    }
    if (one_cluster && (cluster_end.empty() || cluster_end.back() != rows))
      cluster_end.push_back(rows);
  };
  for (const std::vector<double*>& g : blocks.local) {
    if (g.empty() || !problem.HasParameterBlock(g[0])) continue;
    std::vector<ceres::ResidualBlockId> ids;
    problem.GetResidualBlocksForParameterBlock(g[0], &ids);
    add_residuals(ids, true);
  }
  std::vector<ceres::ResidualBlockId> all;
  problem.GetResidualBlocks(&all);
  add_residuals(all, false);
}

// J^T J: the kept block dense (a_kk), each eliminated group's diagonal block (a_gg) and their
// coupling (a_kg). False with the error set when two eliminated groups are coupled.
bool NormalEquationBlocks(const ceres::CRSMatrix& crs, const JacobianLayout& layout,
                          const std::vector<int>& group_of, Eigen::MatrixXd* a_kk_out,
                          std::vector<Eigen::MatrixXd>* a_gg, std::vector<Eigen::MatrixXd>* a_kg,
                          std::string* error) {
  const int kept = layout.kept;
  const std::vector<std::pair<int, int>>& groups = layout.groups;
  Eigen::MatrixXd& a_kk = *a_kk_out;
  a_kk = Eigen::MatrixXd::Zero(kept, kept);
  a_gg->assign(groups.size(), Eigen::MatrixXd());
  a_kg->assign(groups.size(), Eigen::MatrixXd());
  for (size_t g = 0; g < groups.size(); ++g) {
    (*a_gg)[g] = Eigen::MatrixXd::Zero(groups[g].second, groups[g].second);
    (*a_kg)[g] = Eigen::MatrixXd::Zero(kept, groups[g].second);
  }
  for (int r = 0; r < crs.num_rows; ++r) {
    const int begin = crs.rows[r], end = crs.rows[r + 1];
    for (int i = begin; i < end; ++i) {
      const int ci = crs.cols[i];
      const double vi = crs.values[i];
      for (int j = begin; j < end; ++j) {
        const int cj = crs.cols[j];
        const double v = vi * crs.values[j];
        if (ci < kept && cj < kept) {
          a_kk(ci, cj) += v;
        } else if (ci < kept) {
          const int g = group_of[cj];
          (*a_kg)[g](ci, cj - groups[g].first) += v;
        } else if (cj >= kept) {
          const int g = group_of[ci];
          if (group_of[cj] != g) {
            *error = "the eliminated parameter blocks are coupled to each other";
            return false;
          }
          (*a_gg)[g](ci - groups[g].first, cj - groups[g].first) += v;
        }
      }
    }
  }
  return true;
}

// One camera's theta x kept lift of its free blocks (the rotation stays in its tangent, the
// others lift to their values).
Eigen::MatrixXd CameraLift(const ceres::Problem& problem, const CameraParameterBlocks& b,
                           const JacobianLayout& layout) {
  const int nt = CameraThetaSize(b.num_dist);
  const std::pair<double*, int> all[] = {{b.intr, 0},
                                         {b.num_dist > 0 ? b.dist : nullptr, 4},
                                         {b.q, 4 + b.num_dist},
                                         {b.t, 7 + b.num_dist},
                                         {b.time_offset, 10 + b.num_dist}};
  Eigen::MatrixXd lift = Eigen::MatrixXd::Zero(nt, layout.kept);
  for (const auto& [block, offset] : all) {
    if (!IsFreeBlock(problem, block)) continue;
    const int col = layout.first_col.at(block);
    const int ts = problem.ParameterBlockTangentSize(block);
    if (block == b.q) {
      lift.block(offset, col, 3, 3).setIdentity();
      continue;
    }
    const Eigen::MatrixXd l = Lift(problem, block);
    const int rows = block == b.dist ? b.num_dist : static_cast<int>(l.rows());
    lift.block(offset, col, rows, ts) = l.topRows(rows);
    if (block == b.intr && b.fixed_aspect > 0) lift.row(1) = b.fixed_aspect * lift.row(0);
  }
  return lift;
}

}  // namespace

bool ComputeCameraCovariances(ceres::Problem* problem, const CovarianceBlocks& blocks,
                              int num_threads, std::vector<Eigen::MatrixXd>* covariances,
                              std::vector<Eigen::MatrixXd>* global_covariances,
                              std::vector<Eigen::MatrixXd>* robust_covariances,
                              ClusterCorrection correction, std::string* error) {
  JacobianLayout layout;
  layout.eopt.num_threads = num_threads;
  layout.eopt.apply_loss_function = true;
  LayOutColumns(*problem, blocks, &layout);
  LayOutClusterRows(*problem, blocks, &layout);
  const int total = layout.total, kept = layout.kept;
  const std::vector<std::pair<int, int>>& groups = layout.groups;
  ceres::CRSMatrix crs;
  std::vector<double> residuals;
  if (!problem->Evaluate(layout.eopt, nullptr, &residuals, nullptr, &crs)) {
    *error = "the bundle adjustment's Jacobian could not be evaluated";
    return false;
  }
  std::vector<int> group_of(total, -1);
  for (size_t g = 0; g < groups.size(); ++g)
    for (int k = 0; k < groups[g].second; ++k) group_of[groups[g].first + k] = static_cast<int>(g);
  Eigen::MatrixXd a_kk;
  std::vector<Eigen::MatrixXd> a_gg, a_kg;
  if (!NormalEquationBlocks(crs, layout, group_of, &a_kk, &a_gg, &a_kg, error)) return false;
  // Schur complement of the eliminated groups, then its (pseudo-)inverse.
  Eigen::MatrixXd schur = a_kk;
  for (size_t g = 0; g < groups.size(); ++g)
    schur.noalias() -= a_kg[g] * PseudoInverse(a_gg[g]) * a_kg[g].transpose();
  const Eigen::MatrixXd cov = PseudoInverse(schur);
  // Clustered (sandwich) covariance: A^-1 (sum over clusters of g g^T) A^-1 with g = J_c^T r_c,
  // the kept rows of A^-1 being [S^-1, -S^-1 A_kg A_gg^-1]. It needs no sigma^2 (the residuals
  // themselves say how large and how correlated the errors of a cluster are).
  Eigen::MatrixXd robust = Eigen::MatrixXd::Zero(kept, kept);
  if (robust_covariances) {
    const InverseBlocks inverse = MakeInverseBlocks(cov, a_gg, a_kg);
    int row = 0;
    for (int end_row : layout.cluster_end) {
      const Eigen::VectorXd h =
          ClusterShift(crs, residuals, row, end_row, kept, groups, group_of, inverse, correction);
      robust.noalias() += h * h.transpose();
      row = end_row;
    }
  }
  covariances->assign(blocks.cameras.size(), Eigen::MatrixXd());
  if (robust_covariances) robust_covariances->assign(blocks.cameras.size(), Eigen::MatrixXd());
  for (size_t c = 0; c < blocks.cameras.size(); ++c) {
    const Eigen::MatrixXd lift = CameraLift(*problem, blocks.cameras[c], layout);
    (*covariances)[c] = lift * cov * lift.transpose();
    if (robust_covariances) (*robust_covariances)[c] = lift * robust * lift.transpose();
  }
  if (global_covariances) {
    global_covariances->clear();
    for (double* g : blocks.global) {
      const int ts = problem->HasParameterBlock(g) ? problem->ParameterBlockTangentSize(g) : 0;
      global_covariances->push_back(
          IsFreeBlock(*problem, g)
              ? Eigen::MatrixXd(cov.block(layout.first_col.at(g), layout.first_col.at(g), ts, ts))
              : Eigen::MatrixXd(Eigen::MatrixXd::Zero(ts, ts)));
    }
  }
  return true;
}

CameraUncertainty DescribeCameraUncertainty(const Camera& camera, const Eigen::MatrixXd& covariance,
                                            double working_distance_m,
                                            const UncertaintyOptions& options) {
  const int nd = static_cast<int>(camera.dist.size());
  if (covariance.rows() != CameraThetaSize(nd) || covariance.cols() != CameraThetaSize(nd))
    throw std::invalid_argument("DescribeCameraUncertainty: covariance must be theta-sized");
  CameraUncertainty u;
  u.name = camera.name;
  const auto sd = [&](int k) { return std::sqrt(std::max(covariance(k, k), 0.0)); };
  u.fx_std_px = sd(0);
  u.fy_std_px = sd(1);
  u.cx_std_px = sd(2);
  u.cy_std_px = sd(3);
  for (int k = 0; k < nd; ++k) u.dist_std.push_back(sd(4 + k));
  u.focal_std_percent = 100 * std::max(u.fx_std_px / camera.fx(), u.fy_std_px / camera.fy());
  u.intrinsics_fixed = covariance.topLeftCorner(4, 4).isZero(0);
  u.time_offset_std_ms = 1e3 * sd(10 + nd);
  u.working_distance_m = working_distance_m;
  u.covariance = covariance;
  const Eigen::VectorXd steps = Steps(camera);
  const Eigen::MatrixXd pose_cov = covariance.block(4 + nd, 4 + nd, 6, 6);
  // Rotation error vector (R' R^T as angle-axis) and centre -R^T t, against the pose tangent.
  const auto pose_delta = [&](const Eigen::VectorXd& d6) {
    Eigen::VectorXd full = Eigen::VectorXd::Zero(CameraThetaSize(nd));
    full.segment<6>(4 + nd) = d6;
    return Perturbed(camera, full);
  };
  const auto rotation = [&](const Eigen::VectorXd& d6) -> Eigen::VectorXd {
    const Eigen::AngleAxisd aa(pose_delta(d6).cam_from_world.rotation *
                               camera.cam_from_world.rotation.conjugate());
    return aa.angle() * aa.axis();
  };
  const auto centre = [&](const Eigen::VectorXd& d6) -> Eigen::VectorXd {
    return pose_delta(d6).CenterInWorld();
  };
  const Eigen::MatrixXd jr = NumericJacobian(rotation, 3, steps.segment<6>(4 + nd));
  const Eigen::MatrixXd jc = NumericJacobian(centre, 3, steps.segment<6>(4 + nd));
  u.rotation_std_deg =
      kRadToDeg * std::sqrt(std::max((jr * pose_cov * jr.transpose()).trace(), 0.0));
  u.centre_std_mm = 1e3 * std::sqrt(std::max((jc * pose_cov * jc.transpose()).trace(), 0.0));
  if (working_distance_m > 0)
    ProjectionMap(camera, covariance, steps, working_distance_m, options.map_columns, &u);
  return u;
}

std::vector<std::string> UncertaintyWarnings(const CalibrationUncertainty& u,
                                             const UncertaintyOptions& options) {
  std::vector<std::string> out;
  for (const CameraUncertainty& c : u.cameras) {
    const bool known = !c.intrinsics_fixed || !c.intrinsics_std_source.empty();
    if (known && c.focal_std_percent > options.max_focal_std_percent) {
      std::string what = "camera " + c.name + ": focal length known to only " +
                         Fmt("%.1f", c.focal_std_percent) +
                         "% (1 std); record an intrinsics take "
                         "for it (--intrinsics-take: the board close to this camera, filling the "
                         "image, tilted 30-45 degrees in turn each way) or give known intrinsics "
                         "(--intrinsics)";
      if (c.median_tilt_deg < options.min_median_tilt_deg)
        what += "; its board views are nearly fronto-parallel (median tilt " +
                Fmt("%.0f", c.median_tilt_deg) + " deg): tilt the board more";
      out.push_back(what);
    }
    if (c.coverage < options.min_coverage)
      out.push_back("camera " + c.name + ": the board covers only " +
                    Fmt("%.0f", 100 * c.coverage) +
                    "% of the image (10 x 10 grid); come closer and move the board into the "
                    "corners and edges of this camera's view");
  }
  return out;
}

cv::Mat ProjectionUncertaintyImage(const CameraUncertainty& u, int width, int height,
                                   double scale_max_px) {
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(0, 0, 0));
  if (u.map_cols == 0 || u.map_rows == 0) return out;
  const double top = std::max(scale_max_px, u.projection_std_max_px);
  cv::Mat small(u.map_rows, u.map_cols, CV_32F);
  for (int r = 0; r < u.map_rows; ++r)
    for (int c = 0; c < u.map_cols; ++c)
      small.at<float>(r, c) = static_cast<float>(std::min(
          255.0, 255.0 * u.projection_std_px[static_cast<size_t>(r) * u.map_cols + c] / top));
  cv::Mat big, grey;
  cv::resize(small, big, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
  big.convertTo(grey, CV_8U);
  cv::applyColorMap(grey, out, cv::COLORMAP_JET);
  // Cells without a value (NaN: the model folds over there) stay black.
  cv::Mat invalid_small(u.map_rows, u.map_cols, CV_8U, cv::Scalar(0)), invalid;
  for (int r = 0; r < u.map_rows; ++r)
    for (int c = 0; c < u.map_cols; ++c)
      if (!std::isfinite(u.projection_std_px[static_cast<size_t>(r) * u.map_cols + c]))
        invalid_small.at<uint8_t>(r, c) = 255;
  cv::resize(invalid_small, invalid, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  out.setTo(cv::Scalar(0, 0, 0), invalid);
  const double font = std::max(0.5, width / 1600.0);
  const std::string label = u.name + ": projection std at " + Fmt("%.2f", u.working_distance_m) +
                            " m, median " + Fmt("%.3f", u.projection_std_median_px) + " px, max " +
                            Fmt("%.3f", u.projection_std_max_px) + " px (scale 0-" +
                            Fmt("%.2f", top) + " px)";
  cv::putText(out, label, cv::Point(10, static_cast<int>(30 * font)), cv::FONT_HERSHEY_SIMPLEX,
              font, cv::Scalar(255, 255, 255), std::max(1, static_cast<int>(2 * font)),
              cv::LINE_AA);
  return out;
}

}  // namespace mvcap
