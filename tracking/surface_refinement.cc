#include "tracking/surface_refinement.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "core/parallel_for.h"
#include "render/mesh_normals.h"
#include "render/rasterizer.h"
#include "tracking/pose_space.h"
#include "tracking/silhouette.h"

namespace mvcap {
namespace {

using Neighbours = std::vector<std::vector<int>>;

Neighbours VertexNeighbours(int num_vertices, const Eigen::MatrixX3i& F) {
  Neighbours n(num_vertices);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      n[F(f, k)].push_back(F(f, (k + 1) % 3));
      n[F(f, k)].push_back(F(f, (k + 2) % 3));
    }
  for (std::vector<int>& v : n) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
  }
  return n;
}

bool Inside(const cv::Mat& mask, const Eigen::Vector2d& px) {
  const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
  return x >= 0 && y >= 0 && x < mask.cols && y < mask.rows && mask.at<uchar>(y, x) != 0;
}

/// Signed distance in pixels from `p` along the unit direction `u` to the edge of `mask`: the
/// distance to leave it when `p` is inside (+), minus the distance to enter it when outside;
/// NaN when no edge lies within max_steps steps of `step_px`.
double EdgeDistancePx(const cv::Mat& mask, const Eigen::Vector2d& p, const Eigen::Vector2d& u,
                      double step_px, int max_steps) {
  const bool inside = Inside(mask, p);
  const double dir = inside ? 1.0 : -1.0;
  int k = 0;
  while (k < max_steps && Inside(mask, p + dir * (k + 1) * step_px * u) == inside) ++k;
  if (k >= max_steps) return NAN;
  return dir * (k + 0.5) * step_px;
}

/// Observations of one (frame, camera): for each outline vertex, the signed distance in metres
/// along its normal to the silhouette's edge (+ = the body reaches further out).
void ObserveView(const Camera& camera, const Eigen::MatrixX3d& V, const Eigen::MatrixX3d& N,
                 const Eigen::MatrixX3i& F, const cv::Mat& mask,
                 const SurfaceRefineOptions& options, std::vector<std::vector<float>>* obs,
                 double* iou) {
  cv::Mat model;
  RasterizeSilhouette(camera, V, F, RasterOptions(), &model);
  const cv::Mat silhouette = mask > 0;
  *iou = MaskIoU(model > 0, silhouette);
  const Eigen::Vector3d centre = camera.CenterInWorld();
  constexpr double kWalkStepPx = 0.5;
  for (int i = 0; i < V.rows(); ++i) {
    const Eigen::Vector3d x = V.row(i).transpose(), n = N.row(i).transpose();
    const Eigen::Vector3d ray = (x - centre).normalized();
    if (std::abs(n.dot(ray)) > options.outline_cos) continue;
    const auto p = camera.Project(x);
    const auto q = camera.Project(x + 0.01 * n);
    if (!p || !q || !camera.InImage(*p)) continue;
    const Eigen::Vector2d d = *q - *p;
    if (d.norm() < 1e-6) continue;
    const Eigen::Vector2d u = d.normalized();
    if (Inside(model, *p + options.outline_probe_px * u)) continue;  // not on the outline
    const double m_per_px = 0.01 / d.norm();  // normal offset per pixel of image motion
    const int max_steps = static_cast<int>(options.max_offset_m / m_per_px / kWalkStepPx);
    // The vertex may sit up to outline_probe_px inside the model's edge: both edges are found
    // along u from the same point, and the offset is their difference.
    const double model_edge = EdgeDistancePx(model, *p, u, kWalkStepPx, max_steps);
    const double silhouette_edge = EdgeDistancePx(silhouette, *p, u, kWalkStepPx, max_steps);
    if (!std::isfinite(model_edge) || !std::isfinite(silhouette_edge)) continue;
    (*obs)[i].push_back(static_cast<float>((silhouette_edge - model_edge) * m_per_px));
  }
}

/// Median per vertex (0 and count 0 where fewer than min_observations).
void Medians(std::vector<std::vector<float>>* obs, int min_observations, Eigen::VectorXd* median,
             Eigen::VectorXi* count) {
  const int n = static_cast<int>(obs->size());
  *median = Eigen::VectorXd::Zero(n);
  *count = Eigen::VectorXi::Zero(n);
  for (int i = 0; i < n; ++i) {
    std::vector<float>& o = (*obs)[i];
    if (static_cast<int>(o.size()) < min_observations) continue;
    std::nth_element(o.begin(), o.begin() + o.size() / 2, o.end());
    (*median)[i] = o[o.size() / 2];
    (*count)[i] = static_cast<int>(o.size());
  }
}

/// Screened smoothing: Jacobi sweeps of (w_i + deg_i) d_i = w_i m_i + sum_j d_j, w_i =
/// data_weight for an observed vertex, 0 otherwise.
Eigen::VectorXd Smooth(const Eigen::VectorXd& median, const Eigen::VectorXi& count,
                       const Neighbours& nbrs, const SurfaceRefineOptions& options) {
  Eigen::VectorXd d = median, next(d.size());
  for (int it = 0; it < options.smoothing_iterations; ++it) {
    for (int i = 0; i < d.size(); ++i) {
      const double w = count[i] > 0 ? options.data_weight : 0.0;
      double s = w * median[i];
      for (int j : nbrs[i]) s += d[j];
      const double denom = w + static_cast<double>(nbrs[i].size());
      next[i] = denom > 0 ? s / denom : 0.0;
    }
    d.swap(next);
  }
  return d;
}

}  // namespace

void SurfaceRefineOptions::Check() const {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("SurfaceRefineOptions: " + what);
  };
  if (rounds < 1 || rounds > 20) bad("rounds must be in 1..20");
  if (!(max_offset_m > 0 && max_offset_m <= 0.2)) bad("max_offset_m must be in (0, 0.2]");
  if (!(outline_cos > 0 && outline_cos < 1)) bad("outline_cos must be in (0, 1)");
  if (!(outline_probe_px >= 1 && outline_probe_px <= 10))
    bad("outline_probe_px must be in [1, 10]");
  if (min_observations < 1) bad("min_observations must be >= 1");
  if (smoothing_iterations < 0) bad("smoothing_iterations must be >= 0");
  if (!(data_weight > 0)) bad("data_weight must be > 0");
  if (!(step > 0 && step <= 1)) bad("step must be in (0, 1]");
  if (pose_rounds < 1) bad("pose_rounds must be >= 1");
  if (threads < 1) bad("threads must be >= 1");
}

std::string SurfaceRefineSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "surface refined: %d rounds, IoU %.4f -> %.4f, %d vertices observed, offsets rms "
                "%.1f mm, max %.1f mm, %.1f s",
                rounds, initial_iou, final_iou, observed_vertices, 1000 * rms_offset_m,
                1000 * max_abs_offset_m, seconds);
  return buf;
}

bool RefineSurface(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                   const std::vector<std::vector<cv::Mat>>& masks, const std::vector<Pose>& poses,
                   const SurfaceRefineOptions& options, SkinnedMesh* refined,
                   SurfaceRefineSummary* summary, std::string* error) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  auto fail = [&](const std::string& what) {
    if (error) *error = "RefineSurface: " + what;
    return false;
  };
  const int nf = static_cast<int>(masks.size()), nc = static_cast<int>(cameras.size());
  if (nf == 0) return fail("no frames");
  if (static_cast<int>(poses.size()) != nf)
    return fail(std::to_string(poses.size()) + " poses for " + std::to_string(nf) + " frames");
  for (int f = 0; f < nf; ++f)
    if (static_cast<int>(masks[f].size()) != nc)
      return fail("frame " + std::to_string(f) + " has " + std::to_string(masks[f].size()) +
                  " masks for " + std::to_string(nc) + " cameras");
  SurfaceRefineSummary sum;
  SkinnedMesh current = body;
  const Eigen::MatrixX3d rest_normals = ComputeVertexNormals(body.mesh.V, body.mesh.F);
  const Neighbours nbrs = VertexNeighbours(body.num_vertices(), body.mesh.F);
  Eigen::VectorXd total = Eigen::VectorXd::Zero(body.num_vertices());

  // Observes every (frame, camera) with `current`; returns the mean IoU of the used pairs.
  auto observe = [&](std::vector<std::vector<float>>* obs) {
    obs->assign(body.num_vertices(), {});
    std::vector<std::vector<std::vector<float>>> per_cam(nc);
    std::vector<double> iou_sum(nc, 0.0);
    std::vector<int> used(nc, 0);
    std::vector<Eigen::MatrixX3d> V(nf), N(nf);
    for (int f = 0; f < nf; ++f) {
      V[f] = SkinVertices(current, poses[f]);
      N[f] = ComputeVertexNormals(V[f], current.mesh.F);
    }
    auto work = [&](int c) {
      per_cam[c].assign(body.num_vertices(), {});
      for (int f = 0; f < nf; ++f) {
        const cv::Mat& m = masks[f][c];
        if (m.empty() || m.cols != cameras[c].image_width || m.rows != cameras[c].image_height)
          continue;
        double iou = 0;
        ObserveView(cameras[c], V[f], N[f], current.mesh.F, m, options, &per_cam[c], &iou);
        iou_sum[c] += iou;
        ++used[c];
      }
    };
    ParallelForStrided(nc, options.threads, work);
    double s = 0;
    int n = 0;
    for (int c = 0; c < nc; ++c) {
      s += iou_sum[c], n += used[c];
      for (int i = 0; i < body.num_vertices(); ++i)
        (*obs)[i].insert((*obs)[i].end(), per_cam[c][i].begin(), per_cam[c][i].end());
    }
    return n > 0 ? s / n : 0.0;
  };

  // Each round observes the current surface; a round that lowers the IoU is undone and ends
  // the refinement.
  std::vector<std::vector<float>> obs;
  double best_iou = -1;
  SkinnedMesh best = current;
  Eigen::VectorXd best_total = total;
  for (int round = 0;; ++round) {
    const double iou = observe(&obs);
    if (round == 0) sum.initial_iou = iou;
    if (iou <= best_iou) break;
    best_iou = iou, best = current, best_total = total;
    sum.rounds = round;
    if (round == options.rounds) break;
    Eigen::VectorXd median;
    Eigen::VectorXi count;
    Medians(&obs, options.min_observations, &median, &count);
    sum.observed_vertices = static_cast<int>((count.array() > 0).count());
    if (sum.observed_vertices == 0) break;
    const Eigen::VectorXd delta = options.step * Smooth(median, count, nbrs, options);
    for (int i = 0; i < body.num_vertices(); ++i) {
      total[i] = std::clamp(total[i] + delta[i], -options.max_offset_m, options.max_offset_m);
      current.mesh.V.row(i) = body.mesh.V.row(i) + total[i] * rest_normals.row(i);
    }
  }
  sum.termination = sum.observed_vertices == 0 ? SurfaceRefineSummary::Termination::kNoObservations
                                               : SurfaceRefineSummary::Termination::kConverged;
  current = best;
  total = best_total;
  sum.final_iou = best_iou;
  sum.rms_offset_m = std::sqrt(total.squaredNorm() / std::max<Eigen::Index>(1, total.size()));
  sum.max_abs_offset_m = total.cwiseAbs().maxCoeff();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  *refined = current;
  if (summary) *summary = sum;
  return true;
}

bool RefineSurfaceAndPoses(const SkinnedMesh& body, const std::vector<Camera>& cameras,
                           const std::vector<std::vector<cv::Mat>>& masks,
                           const TrackerOptions& tracker_options,
                           std::vector<Eigen::VectorXd>* params,
                           const SurfaceRefineOptions& options, SkinnedMesh* refined,
                           SurfaceRefineSummary* summary, std::string* error) {
  options.Check();
  const PoseSpace space = PoseSpace::Standard(body.skeleton);
  SkinnedMesh current = body;
  for (int round = 0; round < options.pose_rounds; ++round) {
    if (round > 0) RefitPoses(current, cameras, masks, tracker_options, params);
    std::vector<Pose> poses;
    for (const Eigen::VectorXd& p : *params) poses.push_back(space.ToPose(p));
    if (!RefineSurface(body, cameras, masks, poses, options, &current, summary, error))
      return false;
  }
  *refined = std::move(current);
  return true;
}

}  // namespace mvcap
