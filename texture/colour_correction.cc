#include "texture/colour_correction.h"

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace mvcap {
namespace {

/// Robustly weighted consensus colour of a point under the current corrections; returns the
/// weighted squared residual sum and its weight through the pointers.
Eigen::Vector3f Consensus(const Correspondence& p, const std::vector<ColourCorrection>& corr,
                          double robust_scale, std::vector<float>* w_out) {
  Eigen::Vector3f m = Eigen::Vector3f::Zero();
  float wsum = 0;
  for (size_t k = 0; k < p.camera.size(); ++k) {
    const ColourCorrection& c = corr[p.camera[k]];
    m += p.weight[k] * (c.gain.cwiseProduct(p.bgr[k]) + c.offset);
    wsum += p.weight[k];
  }
  m /= std::max(wsum, 1e-12f);
  for (int it = 0; it < 2; ++it) {
    Eigen::Vector3f m2 = Eigen::Vector3f::Zero();
    float w2 = 0;
    for (size_t k = 0; k < p.camera.size(); ++k) {
      const ColourCorrection& c = corr[p.camera[k]];
      const Eigen::Vector3f x = c.gain.cwiseProduct(p.bgr[k]) + c.offset;
      const float r = (x - m).norm() / static_cast<float>(robust_scale);
      const float w = p.weight[k] / (1 + r * r);
      (*w_out)[k] = w;
      m2 += w * x;
      w2 += w;
    }
    m = m2 / std::max(w2, 1e-12f);
  }
  return m;
}

double Rms(const std::vector<Correspondence>& points, const std::vector<ColourCorrection>& corr,
           double robust_scale) {
  double sum = 0, wsum = 0;
  std::vector<float> w;
  for (const Correspondence& p : points) {
    w.assign(p.camera.size(), 0);
    const Eigen::Vector3f m = Consensus(p, corr, robust_scale, &w);
    for (size_t k = 0; k < p.camera.size(); ++k) {
      const ColourCorrection& c = corr[p.camera[k]];
      sum += w[k] * (c.gain.cwiseProduct(p.bgr[k]) + c.offset - m).squaredNorm() / 3.0;
      wsum += w[k];
    }
  }
  return wsum > 0 ? std::sqrt(sum / wsum) : 0;
}

}  // namespace

void ColourCorrectionOptions::Check() const {
  if (iterations < 0) throw std::invalid_argument("ColourCorrectionOptions: iterations < 0");
  if (!(prior_weight > 0))
    throw std::invalid_argument("ColourCorrectionOptions: prior_weight <= 0");
  if (!(robust_scale > 0))
    throw std::invalid_argument("ColourCorrectionOptions: robust_scale <= 0");
}

std::string ColourCorrectionSummary::BriefReport() const {
  std::ostringstream s;
  s << points << " shared points, RMS between cameras " << rms_before << " -> " << rms_after
    << " grey levels";
  return s.str();
}

std::vector<ColourCorrection> EstimateColourCorrection(const std::vector<Correspondence>& points_in,
                                                       int num_cameras,
                                                       const ColourCorrectionOptions& o,
                                                       ColourCorrectionSummary* summary) {
  o.Check();
  std::vector<Correspondence> points;
  for (const Correspondence& p : points_in) {
    for (int c : p.camera)
      if (c < 0 || c >= num_cameras)
        throw std::invalid_argument("EstimateColourCorrection: camera out of range");
    if (p.camera.size() >= 2) points.push_back(p);
  }
  std::vector<ColourCorrection> corr(num_cameras);
  ColourCorrectionSummary s;
  s.points = points.size();
  s.rms_before = Rms(points, corr, o.robust_scale);
  double total_w = 0;
  for (const Correspondence& p : points)
    for (float w : p.weight) total_w += w;
  const double prior = o.prior_weight * std::max(1.0, total_w / std::max(1, num_cameras));
  std::vector<float> w;
  for (int it = 0; it < o.iterations; ++it) {
    // Normal equations of each camera's (gain, offset) per channel against the consensus.
    std::vector<std::array<Eigen::Matrix2d, 3>> A(num_cameras);
    std::vector<std::array<Eigen::Vector2d, 3>> b(num_cameras);
    for (int c = 0; c < num_cameras; ++c)
      for (int k = 0; k < 3; ++k) {
        A[c][k] = prior * Eigen::Matrix2d::Identity();
        b[c][k] = Eigen::Vector2d(prior, 0);
      }
    for (const Correspondence& p : points) {
      w.assign(p.camera.size(), 0);
      const Eigen::Vector3f m = Consensus(p, corr, o.robust_scale, &w);
      for (size_t j = 0; j < p.camera.size(); ++j)
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector2d a(p.bgr[j][k], 1.0);
          A[p.camera[j]][k] += w[j] * a * a.transpose();
          b[p.camera[j]][k] += w[j] * a * m[k];
        }
    }
    for (int c = 0; c < num_cameras; ++c)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector2d x = A[c][k].ldlt().solve(b[c][k]);
        corr[c].gain[k] = x[0];
        corr[c].offset[k] = x[1];
      }
    // Gauge: mean gain 1, mean offset 0 (the consensus keeps the cameras' average colour).
    for (int k = 0; k < 3; ++k) {
      double g = 0, off = 0;
      for (const ColourCorrection& c : corr) g += c.gain[k], off += c.offset[k];
      g /= num_cameras, off /= num_cameras;
      for (ColourCorrection& c : corr) {
        c.gain[k] /= g;
        c.offset[k] = (c.offset[k] - off) / g;
      }
    }
  }
  s.rms_after = Rms(points, corr, o.robust_scale);
  if (summary) *summary = s;
  return corr;
}

}  // namespace mvcap
