#include "texture/view_selection.h"

#include <algorithm>
#include <stdexcept>

namespace mvcap {

void ViewSelectionOptions::Check() const {
  if (!(smoothness >= 0)) throw std::invalid_argument("ViewSelectionOptions: smoothness < 0");
  if (iterations < 0) throw std::invalid_argument("ViewSelectionOptions: iterations < 0");
}

Eigen::VectorXi SelectViews(const std::vector<CameraView>& views, const Eigen::MatrixX3i& F,
                            const Eigen::MatrixX3i& nbr, const ViewWeightOptions& weights,
                            const ViewSelectionOptions& options) {
  options.Check();
  const int nf = F.rows(), nc = views.size();
  if (nbr.rows() != nf) throw std::invalid_argument("SelectViews: neighbours must have #F rows");
  // Data costs: 1 - quality / best quality of the face; +inf (large) where the view does not see
  // it.
  constexpr float kUnseen = 1e6f;
  Eigen::MatrixXf cost = Eigen::MatrixXf::Constant(nf, nc, kUnseen);
  const float samples[4][2] = {{1.f / 3, 1.f / 3}, {0.05f, 0.05f}, {0.9f, 0.05f}, {0.05f, 0.9f}};
  for (int f = 0; f < nf; ++f) {
    float best = 0;
    Eigen::VectorXf q = Eigen::VectorXf::Zero(nc);
    for (int c = 0; c < nc; ++c) {
      const CameraView& v = views[c];
      FaceInView corners;
      GatherFace(v, F, f, &corners);
      float wmin = 1e30f;
      for (const auto& s : samples) {
        float w, x, y;
        if (FaceSight(v, corners, s[0], s[1], weights, &w, &x, &y) != Sight::kSeen) w = 0;
        wmin = std::min(wmin, w);
      }
      if (!(wmin > 0)) continue;
      const Eigen::Vector2f a = v.px.row(F(f, 0)), b = v.px.row(F(f, 1)), cc = v.px.row(F(f, 2));
      const float area = 0.5f * std::abs((b - a).x() * (cc - a).y() - (b - a).y() * (cc - a).x());
      q[c] = wmin * area;
      best = std::max(best, q[c]);
    }
    if (best <= 0) continue;
    for (int c = 0; c < nc; ++c)
      if (q[c] > 0) cost(f, c) = 1 - q[c] / best;
  }
  Eigen::VectorXi label(nf);
  for (int f = 0; f < nf; ++f) {
    Eigen::Index c;
    label[f] = cost.row(f).minCoeff(&c) < kUnseen ? static_cast<int>(c) : -1;
  }
  for (int it = 0; it < options.iterations; ++it) {
    int changes = 0;
    for (int f = 0; f < nf; ++f) {
      if (label[f] < 0) continue;
      int best_c = label[f];
      float best_e = 1e30f;
      for (int c = 0; c < nc; ++c) {
        if (cost(f, c) >= kUnseen) continue;
        float e = cost(f, c);
        for (int k = 0; k < 3; ++k) {
          const int g = nbr(f, k);
          if (g >= 0 && label[g] >= 0 && label[g] != c) e += options.smoothness;
        }
        if (e < best_e) best_e = e, best_c = c;
      }
      if (best_c != label[f]) label[f] = best_c, ++changes;
    }
    if (changes == 0) break;
  }
  return label;
}

}  // namespace mvcap
