#include "deform/limb_profile.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mvcap {
namespace {

// Arc length along the polyline of the point closest to p, and whether that point is an end
// of the polyline reached from outside (p beyond the first or the last vertex).
double ClosestArcLength(const std::vector<Eigen::Vector3d>& polyline, const Eigen::Vector3d& p,
                        bool* beyond_ends) {
  double best = std::numeric_limits<double>::infinity(), best_s = 0.0, s0 = 0.0;
  double best_t = 0.0;
  size_t best_segment = 0;
  for (size_t i = 0; i + 1 < polyline.size(); ++i) {
    const Eigen::Vector3d a = polyline[i], ab = polyline[i + 1] - a;
    const double len2 = ab.squaredNorm(), len = std::sqrt(len2);
    const double t_raw = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
    const double t = std::clamp(t_raw, 0.0, 1.0);
    const double d = (a + t * ab - p).squaredNorm();
    if (d < best) best = d, best_s = s0 + t * len, best_t = t_raw, best_segment = i;
    s0 += len;
  }
  *beyond_ends =
      (best_segment == 0 && best_t < 0.0) || (best_segment + 2 == polyline.size() && best_t > 1.0);
  return best_s;
}

}  // namespace

void LimbProfileOptions::Check() const {
  if (!(slice_m > 0)) throw std::invalid_argument("LimbProfileOptions: slice_m must be > 0");
  if (min_samples < 3) throw std::invalid_argument("LimbProfileOptions: min_samples < 3");
  if (smoothing_slices < 0) throw std::invalid_argument("LimbProfileOptions: smoothing_slices < 0");
}

int LimbProfile::SliceAt(double s_m) const {
  const int n = static_cast<int>(count.size());
  return std::clamp(static_cast<int>(std::floor(s_m / slice_m)), 0, std::max(0, n - 1));
}

LimbProfile ComputeLimbProfile(const Eigen::MatrixX3d& points,
                               const std::vector<Eigen::Vector3d>& polyline,
                               const LimbProfileOptions& options) {
  options.Check();
  if (polyline.size() < 2)
    throw std::invalid_argument("ComputeLimbProfile: polyline of < 2 points");
  LimbProfile profile;
  profile.slice_m = options.slice_m;
  for (size_t i = 0; i + 1 < polyline.size(); ++i)
    profile.length_m += (polyline[i + 1] - polyline[i]).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(profile.length_m / options.slice_m)));
  profile.count.assign(n, 0);
  profile.centre.assign(n, Eigen::Vector3d::Zero());
  std::vector<int> slice_of(points.rows(), -1);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    bool beyond = false;
    const double s = ClosestArcLength(polyline, points.row(i).transpose(), &beyond);
    if (beyond) continue;
    const int k = profile.SliceAt(s);
    slice_of[i] = k;
    ++profile.count[k];
    profile.centre[k] += points.row(i).transpose();
  }
  for (int k = 0; k < n; ++k)
    if (profile.count[k] > 0) profile.centre[k] /= profile.count[k];
  std::vector<double> raw(n, 0.0);
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (slice_of[i] >= 0)
      raw[slice_of[i]] += (points.row(i).transpose() - profile.centre[slice_of[i]]).norm();
  for (int k = 0; k < n; ++k)
    if (profile.count[k] > 0) raw[k] /= profile.count[k];
  profile.radius_m.assign(n, 0.0);
  for (int k = 0; k < n; ++k) {
    double sum = 0.0;
    int used = 0;
    for (int j = std::max(0, k - options.smoothing_slices);
         j <= std::min(n - 1, k + options.smoothing_slices); ++j)
      if (profile.count[j] >= options.min_samples) sum += raw[j], ++used;
    profile.radius_m[k] = used > 0 ? sum / used : 0.0;
  }
  return profile;
}

int NarrowestSlice(const LimbProfile& profile, double lo_m, double hi_m, int min_samples,
                   bool local_minimum) {
  const int n = static_cast<int>(profile.count.size());
  int best = -1, best_local = -1;
  for (int k = 0; k < n; ++k) {
    const double s = profile.ArcLength(k);
    if (s < lo_m || s > hi_m || profile.count[k] < min_samples) continue;
    const double r = profile.radius_m[k];
    if (best < 0 || r < profile.radius_m[best]) best = k;
    const bool below_prev =
        k == 0 || profile.count[k - 1] < min_samples || r <= profile.radius_m[k - 1];
    const bool below_next =
        k + 1 >= n || profile.count[k + 1] < min_samples || r <= profile.radius_m[k + 1];
    if (k > 0 && k + 1 < n && below_prev && below_next &&
        (best_local < 0 || r < profile.radius_m[best_local]))
      best_local = k;
  }
  return local_minimum && best_local >= 0 ? best_local : best;
}

int TaperEndSlice(const LimbProfile& profile, double lo_m, double hi_m, int min_samples,
                  double tolerance) {
  const int narrowest = NarrowestSlice(profile, lo_m, hi_m, min_samples, false);
  if (narrowest < 0) return -1;
  const double limit = (1.0 + tolerance) * profile.radius_m[narrowest];
  for (int k = 0; k <= narrowest; ++k)
    if (profile.ArcLength(k) >= lo_m && profile.count[k] >= min_samples &&
        profile.radius_m[k] <= limit)
      return k;
  return narrowest;
}

int WideningSlice(const LimbProfile& profile, int from, double widening, int min_samples) {
  if (from < 0) return -1;
  const double limit = widening * profile.radius_m[from];
  for (int k = from + 1; k < static_cast<int>(profile.count.size()); ++k)
    if (profile.count[k] >= min_samples && profile.radius_m[k] > limit) return k;
  return -1;
}

bool FitAxisLine(const LimbProfile& profile, int a, int b, int min_samples, AxisLine* line,
                 double* cost) {
  a = std::max(a, 0);
  b = std::min(b, static_cast<int>(profile.count.size()) - 1);
  if (b <= a) return false;
  double w = 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int used = 0;
  for (int k = a; k <= b; ++k)
    if (profile.count[k] >= min_samples)
      w += profile.count[k], mean += profile.count[k] * profile.centre[k], ++used;
  if (used < 2) return false;
  mean /= w;
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int k = a; k <= b; ++k)
    if (profile.count[k] >= min_samples) {
      const Eigen::Vector3d d = profile.centre[k] - mean;
      C += profile.count[k] * d * d.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  line->point = mean;
  line->direction = es.eigenvectors().col(2);
  // Towards the limb's end: from the first section to the last.
  if ((profile.centre[b] - profile.centre[a]).dot(line->direction) < 0)
    line->direction = -line->direction;
  *cost = es.eigenvalues()[0] + es.eigenvalues()[1];
  return true;
}

bool FitBentAxis(const LimbProfile& profile, int first, int last, int split_lo, int split_hi,
                 int min_samples, AxisLine* upper, AxisLine* lower, int* split, double* bend_deg) {
  first = std::max(first, 0);
  last = std::min(last, static_cast<int>(profile.count.size()) - 1);
  double best = std::numeric_limits<double>::infinity();
  for (int k = std::max(split_lo, first + 2); k <= std::min(split_hi, last - 2); ++k) {
    AxisLine u, l;
    double cu = 0.0, cl = 0.0;
    if (!FitAxisLine(profile, first, k, min_samples, &u, &cu) ||
        !FitAxisLine(profile, k, last, min_samples, &l, &cl))
      continue;
    if (cu + cl < best) best = cu + cl, *upper = u, *lower = l, *split = k;
  }
  if (!std::isfinite(best)) return false;
  *bend_deg =
      std::acos(std::clamp(upper->direction.dot(lower->direction), -1.0, 1.0)) * 180.0 / M_PI;
  return true;
}

Eigen::Vector3d NearestPointOfLines(const AxisLine& a, const AxisLine& b) {
  const Eigen::Vector3d w = a.point - b.point;
  const double d = a.direction.dot(b.direction);
  const double denom = 1.0 - d * d;
  if (denom < 1e-9) return 0.5 * (a.point + b.Closest(a.point));
  const double ta = (d * b.direction.dot(w) - a.direction.dot(w)) / denom;
  const double tb = (b.direction.dot(w) - d * a.direction.dot(w)) / denom;
  return 0.5 * (a.point + ta * a.direction + b.point + tb * b.direction);
}

}  // namespace mvcap
