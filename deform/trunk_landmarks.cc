#include "deform/trunk_landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace mvcap {
namespace {

// A sample's distance from the sagittal plane on one side and its position.
struct Lateral {
  double l;
  Eigen::Vector3d p;
};

// The widest gap between consecutive values (sorted) starting at `from` or beyond: the
// samples at its ends, or false.
bool WidestGap(std::vector<Lateral> values, double from, Lateral* lo, Lateral* hi) {
  std::sort(values.begin(), values.end(),
            [](const Lateral& a, const Lateral& b) { return a.l < b.l; });
  double best = 0.0;
  for (size_t i = 1; i < values.size(); ++i) {
    if (values[i - 1].l < from || values[i].l - values[i - 1].l <= best) continue;
    best = values[i].l - values[i - 1].l, *lo = values[i - 1], *hi = values[i];
  }
  return best > 0.0;
}

// The armpit of one side (sign +1 left, -1 right): going up, the last slice of the first run
// of at least two slices with an open gap between trunk and arm (one open slice alone is a
// gap between sparse samples).
bool FindArmpit(const Eigen::MatrixX3d& samples, const Eigen::Vector3d& left, double mid_left,
                double sign, double floor_z, double height, const TrunkLandmarkOptions& o,
                Eigen::Vector3d* apex) {
  int run = 0;
  for (double f = o.armpit_lo; f <= o.armpit_hi; f += o.slice_step) {
    const double z = floor_z + f * height;
    std::vector<Lateral> lateral;
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
      if (std::abs(samples(i, 2) - z) > 0.5 * o.slice * height) continue;
      const double l = sign * (samples.row(i).dot(left.transpose()) - mid_left);
      if (l > 0) lateral.push_back({l, samples.row(i).transpose()});
    }
    Lateral lo, hi;
    const bool open =
        WidestGap(lateral, o.min_lateral * height, &lo, &hi) && hi.l - lo.l >= o.min_gap * height;
    if (!open) {
      if (run >= 2) return true;
      run = 0;
      continue;
    }
    ++run;
    *apex = 0.5 * (lo.p + hi.p);
    apex->z() = z;
  }
  return run >= 2;
}

}  // namespace

void TrunkLandmarkOptions::Check() const {
  if (!(midline_band > 0 && slice > 0 && slice_step > 0 && min_gap > 0 && min_lateral > 0))
    throw std::invalid_argument("TrunkLandmarkOptions: non-positive band, slice, gap or lateral");
  if (!(crotch_lo < crotch_hi && armpit_lo < armpit_hi))
    throw std::invalid_argument("TrunkLandmarkOptions: search range out of order");
}

TrunkLandmarks FindTrunkLandmarks(const Eigen::MatrixX3d& samples, const Eigen::Vector3d& left,
                                  double mid_left, const TrunkLandmarkOptions& options) {
  options.Check();
  TrunkLandmarks out;
  if (samples.rows() == 0) return out;
  const double floor_z = samples.col(2).minCoeff();
  const double height = samples.col(2).maxCoeff() - floor_z;
  double lowest = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < samples.rows(); ++i) {
    const double h = (samples(i, 2) - floor_z) / height;
    if (h < options.crotch_lo || h > options.crotch_hi) continue;
    if (std::abs(samples.row(i).dot(left.transpose()) - mid_left) > options.midline_band * height)
      continue;
    if (samples(i, 2) < lowest) lowest = samples(i, 2), out.crotch = samples.row(i).transpose();
  }
  const double lowest_tenth =
      floor_z + (options.crotch_lo + 0.1 * (options.crotch_hi - options.crotch_lo)) * height;
  out.has_crotch = std::isfinite(lowest) && lowest > lowest_tenth;
  // The left/right coordinate on the sagittal plane (depth and height kept).
  if (out.has_crotch) out.crotch += (mid_left - out.crotch.dot(left)) * left;
  for (int side = 0; side < 2; ++side)
    out.has_armpit[side] = FindArmpit(samples, left, mid_left, side == 0 ? 1.0 : -1.0, floor_z,
                                      height, options, &out.armpit[side]);
  return out;
}

}  // namespace mvcap
