#include "calibration/relative_pose.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <stdexcept>

namespace mvcap {
namespace {

bool IsInlier(const Rigid3d& hypothesis, const Rigid3d& c, const RelativePoseConsensusOptions& o,
              double* rotation_deg) {
  *rotation_deg = RotationDifferenceDeg(hypothesis, c);
  const double max_t =
      std::max(o.min_translation_m, o.max_translation_fraction * hypothesis.translation.norm());
  return *rotation_deg <= o.max_rotation_deg &&
         (c.translation - hypothesis.translation).norm() <= max_t;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

void RelativePoseConsensusOptions::Check() const {
  if (!(max_rotation_deg > 0) || !(max_translation_fraction > 0) || !(min_translation_m >= 0))
    throw std::invalid_argument("RelativePoseConsensusOptions: thresholds must be > 0");
}

RelativePoseConsensus RelativePoseByConsensus(const std::vector<Rigid3d>& candidates,
                                              const RelativePoseConsensusOptions& options) {
  options.Check();
  if (candidates.empty()) throw std::invalid_argument("RelativePoseByConsensus: no candidates");
  size_t best = 0;
  int best_inliers = -1;
  double best_deviation = 0;
  for (size_t h = 0; h < candidates.size(); ++h) {
    int inliers = 0;
    double deviation = 0;
    for (const Rigid3d& c : candidates) {
      double r = 0;
      if (IsInlier(candidates[h], c, options, &r)) {
        ++inliers;
        deviation += r;
      }
    }
    if (inliers > best_inliers || (inliers == best_inliers && deviation < best_deviation)) {
      best = h;
      best_inliers = inliers;
      best_deviation = deviation;
    }
  }
  // Mean of the inliers: the rotation maximising the summed quaternion outer products (chordal
  // L2 mean), the translation averaged.
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int n = 0;
  for (const Rigid3d& c : candidates) {
    double r = 0;
    if (!IsInlier(candidates[best], c, options, &r)) continue;
    const Eigen::Vector4d q = c.rotation.normalized().coeffs();
    m += q * q.transpose();
    t += c.translation;
    ++n;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(m);
  Eigen::Vector4d q = es.eigenvectors().col(3);  // largest eigenvalue last
  Eigen::Quaterniond mean(q[3], q[0], q[1], q[2]);
  if (mean.w() < 0) mean.coeffs() *= -1;
  RelativePoseConsensus out;
  out.b_from_a = Rigid3d(mean.normalized(), t / n);
  out.candidates = static_cast<int>(candidates.size());
  out.inliers = n;
  return out;
}

RelativePoseSpread SpreadAround(const Rigid3d& b_from_a, const std::vector<Rigid3d>& candidates,
                                const RelativePoseConsensusOptions& options) {
  options.Check();
  RelativePoseSpread s;
  s.candidates = static_cast<int>(candidates.size());
  std::vector<double> rot, trans;
  for (const Rigid3d& c : candidates) {
    double r = 0;
    if (IsInlier(b_from_a, c, options, &r)) ++s.inliers;
    rot.push_back(r);
    trans.push_back(1e3 * (c.translation - b_from_a.translation).norm());
  }
  s.median_rotation_deg = Median(rot);
  s.median_translation_mm = Median(trans);
  return s;
}

}  // namespace mvcap
