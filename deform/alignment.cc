#include "deform/alignment.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace mvcap {
namespace {

Eigen::MatrixX3d Subsample(const Eigen::MatrixX3d& P, int count) {
  const Eigen::Index n = P.rows();
  const Eigen::Index m = std::min<Eigen::Index>(n, count);
  Eigen::MatrixX3d out(m, 3);
  for (Eigen::Index i = 0; i < m; ++i) out.row(i) = P.row(i * n / m);
  return out;
}

double OneSidedMeanSquared(const Eigen::MatrixX3d& A, const Eigen::MatrixX3d& B) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < A.rows(); ++i)
    sum += (B.rowwise() - A.row(i)).rowwise().squaredNorm().minCoeff();
  return sum / A.rows();
}

double SymmetricRms(const Eigen::MatrixX3d& A, const Eigen::MatrixX3d& B) {
  return std::sqrt(0.5 * (OneSidedMeanSquared(A, B) + OneSidedMeanSquared(B, A)));
}

}  // namespace

Eigen::MatrixX3d Similarity3d::Apply(const Eigen::MatrixX3d& P) const {
  return ((scale * P * R.transpose()).rowwise() + t.transpose());
}

Similarity3d Similarity3d::Inverse() const {
  Similarity3d inv;
  inv.scale = 1.0 / scale;
  inv.R = R.transpose();
  inv.t = -inv.scale * (inv.R * t);
  return inv;
}

void PcaAlignmentOptions::Check() const {
  if (check_points < 10) throw std::invalid_argument("PcaAlignmentOptions: check_points < 10");
}

std::string PcaAlignmentSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "PCA alignment: scale %.4f, candidate %d, NN rms %.4f m (before %.4f m, next best "
                "%.4f m)",
                scale, candidate, rms_after_m, rms_before_m, rms_second_best_m);
  return buf;
}

bool PcaAlign(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3d& template_V,
              const PcaAlignmentOptions& options, Similarity3d* template_from_scan,
              PcaAlignmentSummary* summary, std::string* error) {
  options.Check();
  if (scan_V.rows() < 4 || template_V.rows() < 4) {
    *error = "PCA alignment needs at least 4 points per mesh";
    return false;
  }
  if (!scan_V.allFinite() || !template_V.allFinite()) {
    *error = "PCA alignment: non-finite coordinates";
    return false;
  }
  auto pca = [](const Eigen::MatrixX3d& P, Eigen::Vector3d* mean, Eigen::Matrix3d* axes,
                Eigen::Vector3d* var) {
    *mean = P.colwise().mean().transpose();
    const Eigen::MatrixX3d C = P.rowwise() - mean->transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C.transpose() * C / double(P.rows()));
    // Descending variance.
    for (int k = 0; k < 3; ++k) {
      axes->col(k) = es.eigenvectors().col(2 - k);
      (*var)(k) = es.eigenvalues()(2 - k);
    }
    if (axes->determinant() < 0) axes->col(2) *= -1.0;
  };
  Eigen::Vector3d ms, mt, vs, vt;
  Eigen::Matrix3d As, At;
  pca(scan_V, &ms, &As, &vs);
  pca(template_V, &mt, &At, &vt);
  if (!(vs(2) > 1e-12 * vs(0)) || !(vt(2) > 1e-12 * vt(0))) {
    *error = "PCA alignment: a mesh is flat (zero variance along an axis)";
    return false;
  }
  const double scale = options.estimate_scale ? std::sqrt(vt.sum() / vs.sum()) : 1.0;
  const Eigen::MatrixX3d S = Subsample(scan_V, options.check_points).rowwise() - ms.transpose();
  const Eigen::MatrixX3d T = Subsample(template_V, options.check_points).rowwise() - mt.transpose();
  const int signs[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  double best = std::numeric_limits<double>::infinity(), second = best;
  int best_c = -1;
  Eigen::Matrix3d best_R;
  for (int c = 0; c < 4; ++c) {
    Eigen::Matrix3d D = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) D(k, k) = signs[c][k];
    const Eigen::Matrix3d R = At * D * As.transpose();
    const double rms = SymmetricRms(scale * S * R.transpose(), T);
    if (rms < best) {
      second = best;
      best = rms;
      best_c = c;
      best_R = R;
    } else if (rms < second) {
      second = rms;
    }
  }
  template_from_scan->scale = scale;
  template_from_scan->R = best_R;
  template_from_scan->t = mt - scale * best_R * ms;
  if (summary) {
    summary->scale = scale;
    summary->rms_before_m = SymmetricRms(S, T);
    summary->rms_after_m = best;
    summary->rms_second_best_m = second;
    summary->candidate = best_c;
  }
  return true;
}

}  // namespace mvcap
