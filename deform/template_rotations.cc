#include "deform/template_rotations.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <set>
#include <stdexcept>
#include <string>

namespace mvcap {
namespace {

// The rotation R minimising sum |R (a_i - ā) - (b_i - b̄)|^2 over the listed rows.
Eigen::Quaterniond CentredKabsch(const Eigen::MatrixX3d& A, const Eigen::MatrixX3d& B,
                                 const std::vector<int>& rows) {
  Eigen::RowVector3d ca = Eigen::RowVector3d::Zero(), cb = Eigen::RowVector3d::Zero();
  for (int i : rows) ca += A.row(i), cb += B.row(i);
  ca /= static_cast<double>(rows.size());
  cb /= static_cast<double>(rows.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (int i : rows) C += (B.row(i) - cb).transpose() * (A.row(i) - ca);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1.0;
  return Eigen::Quaterniond(svd.matrixU() * D * svd.matrixV().transpose()).normalized();
}

// Second largest over largest eigenvalue of the points' scatter about their centroid (0 for
// collinear points).
double Planarity(const Eigen::MatrixX3d& V, const std::vector<int>& rows) {
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
  for (int i : rows) c += V.row(i);
  c /= static_cast<double>(rows.size());
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (int i : rows) S += (V.row(i) - c).transpose() * (V.row(i) - c);
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(S).eigenvalues();
  return ev(2) > 0 ? ev(1) / ev(2) : 0.0;
}

}  // namespace

void TemplateMarkerRotations::Options::Check() const {
  if (min_points < 3) throw std::invalid_argument("TemplateMarkerRotations: min_points < 3");
  if (max_rings < 1) throw std::invalid_argument("TemplateMarkerRotations: max_rings < 1");
}

bool TemplateMarkerRotations::Precompute(const Eigen::MatrixX3d& V_rest, const Eigen::MatrixX3i& F,
                                         const std::vector<int>& markers, const Options& options,
                                         std::string* error) {
  options.Check();
  const int n = static_cast<int>(V_rest.rows());
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= n))
    throw std::invalid_argument("TemplateMarkerRotations: face index out of range");
  std::vector<std::vector<int>> adjacency(n);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      adjacency[F(f, c)].push_back(F(f, (c + 1) % 3));
      adjacency[F(f, c)].push_back(F(f, (c + 2) % 3));
    }
  rest_ = V_rest;
  neighbourhood_.clear();
  for (size_t k = 0; k < markers.size(); ++k) {
    const int v = markers[k];
    if (v < 0 || v >= n)
      throw std::invalid_argument("TemplateMarkerRotations: marker out of range");
    std::set<int> seen = {v};
    std::vector<int> ring = {v};
    for (int r = 0; r < options.max_rings; ++r) {
      std::vector<int> next;
      for (int u : ring)
        for (int w : adjacency[u])
          if (seen.insert(w).second) next.push_back(w);
      ring = std::move(next);
      if (static_cast<int>(seen.size()) >= options.min_points &&
          Planarity(V_rest, std::vector<int>(seen.begin(), seen.end())) > 1e-4)
        break;
    }
    std::vector<int> rows(seen.begin(), seen.end());
    if (rows.size() < 3 || !(Planarity(V_rest, rows) > 1e-4)) {
      *error = "template marker " + std::to_string(k) + " (vertex " + std::to_string(v) +
               ") has no non-collinear template neighbourhood";
      return false;
    }
    neighbourhood_.push_back(std::move(rows));
  }
  return true;
}

Eigen::MatrixX4d TemplateMarkerRotations::Compute(const Eigen::MatrixX3d& V) const {
  if (V.rows() != rest_.rows() || rest_.rows() == 0)
    throw std::invalid_argument(
        "TemplateMarkerRotations::Compute: frame size differs from the rest");
  Eigen::MatrixX4d q(static_cast<Eigen::Index>(neighbourhood_.size()), 4);
  for (size_t k = 0; k < neighbourhood_.size(); ++k) {
    Eigen::Quaterniond r = CentredKabsch(rest_, V, neighbourhood_[k]);
    if (r.w() < 0) r.coeffs() = -r.coeffs();
    q.row(static_cast<Eigen::Index>(k)) << r.w(), r.x(), r.y(), r.z();
  }
  return q;
}

}  // namespace mvcap
