#include "texture/seam_levelling.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/parallel_for.h"
#include "texture/face_adjacency.h"
#include "texture/seam_metrics.h"

namespace mvcap {
namespace {

Eigen::Vector3f ToFloat(const Eigen::Vector3f& c) { return c; }
Eigen::Vector3f ToFloat(const cv::Vec3b& c) { return Eigen::Vector3f(c[0], c[1], c[2]); }

void AddCorrection(const Eigen::Vector3d& g, Eigen::Vector3f* c) {
  for (int ch = 0; ch < 3; ++ch)
    (*c)[ch] = std::clamp(static_cast<float>((*c)[ch] + g[ch]), 0.0f, 255.0f);
}
void AddCorrection(const Eigen::Vector3d& g, cv::Vec3b* c) {
  for (int ch = 0; ch < 3; ++ch) (*c)[ch] = cv::saturate_cast<uint8_t>((*c)[ch] + g[ch]);
}

}  // namespace

void SeamLevellingOptions::Check() const {
  if (!(smoothness > 0) || !(damping > 0))
    throw std::invalid_argument("SeamLevellingOptions: smoothness and damping must be > 0");
  if (samples_per_edge < 1)
    throw std::invalid_argument("SeamLevellingOptions: samples_per_edge < 1");
}

std::string SeamLevellingSummary::BriefReport() const {
  std::ostringstream s;
  s << "seam levelling: " << unknowns << " vertex copies, " << seam_samples << " seam points, jump "
    << seam_jump_before << " -> " << seam_jump_after << " grey levels, correction mean "
    << mean_abs_correction << " max " << max_abs_correction;
  return s.str();
}

SeamLeveller::SeamLeveller(const Eigen::MatrixX3i& F, const Atlas& atlas, const TexelMap& map,
                           const SeamLevellingOptions& options)
    : options_(options), map_(&map) {
  options.Check();
  atlas.Check(F.rows());
  if (map.width != atlas.width || map.height != atlas.height)
    throw std::invalid_argument("SeamLeveller: texel map does not match the atlas");
  std::map<std::pair<int, int>, int> unknown;  // (vertex, chart) -> unknown
  corner_unknown_.resize(F.rows(), 3);
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      corner_unknown_(f, k) = unknown
                                  .emplace(std::make_pair(F(f, k), atlas.face_chart[f]),
                                           static_cast<int>(unknown.size()))
                                  .first->second;
  solver_rows_ = unknown.size();
  AddSeamPoints(F, atlas, map);
  Factorise(F);
}

void SeamLeveller::AddSeamPoints(const Eigen::MatrixX3i& F, const Atlas& atlas,
                                 const TexelMap& map) {
  // The texels around a UV point that belong to `chart`, with bilinear weights.
  auto lookup = [&](const Eigen::Vector2d& p, int chart, Side* side) {
    const int x0 = static_cast<int>(std::floor(p.x())), y0 = static_cast<int>(std::floor(p.y()));
    const float fx = static_cast<float>(p.x() - x0), fy = static_cast<float>(p.y() - y0);
    float total = 0;
    side->n_texels = 0;
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const int x = x0 + dx, y = y0 + dy;
        if (x < 0 || y < 0 || x >= map.width || y >= map.height) continue;
        const int t = map.index.at<int32_t>(y, x);
        if (t < 0 || atlas.face_chart[map.face[t]] != chart) continue;
        const float w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
        if (w <= 0) continue;
        side->texel[side->n_texels] = t;
        side->texel_weight[side->n_texels++] = w;
        total += w;
      }
    for (int j = 0; j < side->n_texels; ++j) side->texel_weight[j] /= total;
    return side->n_texels > 0;
  };
  const Eigen::MatrixX3i nbr = FaceAdjacency(F);
  const int n = options_.samples_per_edge;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int g = nbr(f, k);
      if (g < f || atlas.face_chart[f] == atlas.face_chart[g]) continue;  // each seam edge once
      const int kg = SharedEdgeCorner(F, f, k, g);
      if (kg < 0) continue;
      for (int s = 0; s < n; ++s) {
        const double t = (s + 0.5) / n;
        SeamPoint p;
        p.left.unknown_a = corner_unknown_(f, k),
        p.left.unknown_b = corner_unknown_(f, (k + 1) % 3);
        p.left.t = static_cast<float>(t);
        p.right.unknown_a = corner_unknown_(g, kg),
        p.right.unknown_b = corner_unknown_(g, (kg + 1) % 3);
        p.right.t = static_cast<float>(1 - t);
        if (lookup(InsideEdgePoint(atlas, f, k, t), atlas.face_chart[f], &p.left) &&
            lookup(InsideEdgePoint(atlas, g, kg, 1 - t), atlas.face_chart[g], &p.right))
          points_.push_back(p);
      }
    }
}

void SeamLeveller::Factorise(const Eigen::MatrixX3i& F) {
  std::vector<Eigen::Triplet<double>> normal;
  const double seam_w = 1.0 / options_.samples_per_edge;
  for (const SeamPoint& p : points_) {
    const int idx[4] = {p.left.unknown_a, p.left.unknown_b, p.right.unknown_a, p.right.unknown_b};
    const double coef[4] = {1.0 - p.left.t, p.left.t, -(1.0 - p.right.t), -p.right.t};
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) normal.emplace_back(idx[i], idx[j], seam_w * coef[i] * coef[j]);
  }
  // Every in-chart edge is seen from both its faces: half the weight from each.
  const double smooth_w = 0.5 * options_.smoothness;
  for (int f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = corner_unknown_(f, k), b = corner_unknown_(f, (k + 1) % 3);
      normal.emplace_back(a, a, smooth_w), normal.emplace_back(b, b, smooth_w);
      normal.emplace_back(a, b, -smooth_w), normal.emplace_back(b, a, -smooth_w);
    }
  for (int64_t u = 0; u < solver_rows_; ++u) normal.emplace_back(u, u, options_.damping);
  Eigen::SparseMatrix<double> A(solver_rows_, solver_rows_);
  A.setFromTriplets(normal.begin(), normal.end());
  solver_.compute(A);
  if (solver_.info() != Eigen::Success)
    throw std::runtime_error("SeamLeveller: the normal equations do not factorise");
}

template <typename Colour>
SeamLevellingSummary SeamLeveller::LevelColours(std::vector<Colour>* bgr,
                                                const std::vector<float>& weight,
                                                int threads) const {
  if (static_cast<int>(bgr->size()) != map_->size() ||
      (!weight.empty() && weight.size() != bgr->size()))
    throw std::invalid_argument("SeamLeveller::Level: colours do not match the texel map");
  auto side_colour = [&](const Side& s, Eigen::Vector3f* c) {
    float total = 0;
    *c = Eigen::Vector3f::Zero();
    for (int j = 0; j < s.n_texels; ++j) {
      if (!weight.empty() && !(weight[s.texel[j]] > 0)) continue;
      *c += s.texel_weight[j] * ToFloat((*bgr)[s.texel[j]]);
      total += s.texel_weight[j];
    }
    if (total > 0) *c /= total;
    return total > 0;
  };
  SeamLevellingSummary summary;
  summary.unknowns = static_cast<int>(solver_rows_);
  const double seam_w = 1.0 / options_.samples_per_edge;
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(solver_rows_, 3);
  std::vector<Eigen::Vector3d> jump(points_.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < points_.size(); ++i) {
    const SeamPoint& p = points_[i];
    Eigen::Vector3f left, right;
    if (!side_colour(p.left, &left) || !side_colour(p.right, &right)) continue;
    jump[i] = (right - left).cast<double>();
    rhs.row(p.left.unknown_a) += seam_w * (1.0 - p.left.t) * jump[i].transpose();
    rhs.row(p.left.unknown_b) += seam_w * p.left.t * jump[i].transpose();
    rhs.row(p.right.unknown_a) -= seam_w * (1.0 - p.right.t) * jump[i].transpose();
    rhs.row(p.right.unknown_b) -= seam_w * p.right.t * jump[i].transpose();
    summary.seam_jump_before += jump[i].cwiseAbs().mean();
    ++summary.seam_samples;
  }
  const Eigen::MatrixX3d g = solver_.solve(rhs);
  for (size_t i = 0; i < points_.size(); ++i) {
    if (jump[i].isZero()) continue;
    const SeamPoint& p = points_[i];
    const Eigen::Vector3d left =
        (1.0 - p.left.t) * g.row(p.left.unknown_a) + p.left.t * g.row(p.left.unknown_b);
    const Eigen::Vector3d right =
        (1.0 - p.right.t) * g.row(p.right.unknown_a) + p.right.t * g.row(p.right.unknown_b);
    summary.seam_jump_after += (jump[i] + right - left).cwiseAbs().mean();
  }
  if (summary.seam_samples > 0) {
    summary.seam_jump_before /= summary.seam_samples;
    summary.seam_jump_after /= summary.seam_samples;
  }
  if (solver_rows_ > 0) {
    summary.mean_abs_correction = g.cwiseAbs().mean();
    summary.max_abs_correction = g.cwiseAbs().maxCoeff();
  }
  const TexelMap& map = *map_;
  ParallelForBlocks(map.size(), threads, [&](int begin, int end) {
    // Texels come face by face: the face's three corner corrections are read once per face.
    int face = -1;
    Eigen::Vector3d g0 = Eigen::Vector3d::Zero(), g1 = g0, g2 = g0;
    for (int i = begin; i < end; ++i) {
      const int f = map.face[i];
      if (f != face) {
        face = f;
        g0 = g.row(corner_unknown_(f, 0)), g1 = g.row(corner_unknown_(f, 1)),
        g2 = g.row(corner_unknown_(f, 2));
      }
      const double b1 = map.b1[i], b2 = map.b2[i];
      const Eigen::Vector3d c = (1 - b1 - b2) * g0 + b1 * g1 + b2 * g2;
      AddCorrection(c, &(*bgr)[i]);
    }
  });
  return summary;
}

SeamLevellingSummary SeamLeveller::Level(std::vector<Eigen::Vector3f>* bgr,
                                         const std::vector<float>& weight, int threads) const {
  return LevelColours(bgr, weight, threads);
}

SeamLevellingSummary SeamLeveller::Level(std::vector<cv::Vec3b>* bgr, int threads) const {
  return LevelColours(bgr, {}, threads);
}

}  // namespace mvcap
