#include "deform/low_rank_marker_edit.h"

#include <stdexcept>

namespace mvcap {
namespace {

// A pivot below this fraction of the largest one marks the small dense systems as singular:
// far above their rounding (about 1e-15 relative) and far below the condition of a usable
// marker set.
constexpr double kSingularPivot = 1e-10;

void CheckVertex(int v, int n, const char* what) {
  if (v < 0 || v >= n)
    throw std::invalid_argument(std::string(what) + ": vertex " + std::to_string(v) +
                                " out of range (" + std::to_string(n) + " vertices)");
}

// Row v of the symmetric L times the rows of X: (L X)_v (1 x X.cols()).
Eigen::RowVectorXd LaplacianRowTimes(const Eigen::SparseMatrix<double>& L, int v,
                                     const Eigen::MatrixXd& X) {
  Eigen::RowVectorXd out = Eigen::RowVectorXd::Zero(X.cols());
  for (Eigen::SparseMatrix<double>::InnerIterator it(L, v); it; ++it)
    out += it.value() * X.row(it.row());
  return out;
}

// The fields G_a = L_F0F0⁻¹ e_a of the added vertices, scattered to #V rows (zero on the base
// markers), into the columns of *B from column `first` on.
void GreenColumns(const HarmonicBase& base, const std::vector<int>& vertices, int first,
                  Eigen::MatrixXd* B) {
  const Eigen::Index nf = base.factor->rows();
  Eigen::MatrixXd unit = Eigen::MatrixXd::Zero(nf, static_cast<Eigen::Index>(vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i) unit(base.free_index[vertices[i]], i) = 1.0;
  Eigen::MatrixXd G;
  base.factor->Solve(unit, &G);
  for (Eigen::Index v = 0; v < B->rows(); ++v) {
    const int f = base.free_index[v];
    for (size_t i = 0; i < vertices.size(); ++i)
      (*B)(v, first + static_cast<Eigen::Index>(i)) = f >= 0 ? G(f, i) : 0.0;
  }
}

}  // namespace

bool LowRankDiagonalSolver::Update(const SparseCholesky& base, const std::vector<int>& vertices,
                                   const Eigen::VectorXd& delta, std::string* error) {
  const int n = base.rows();
  const int r = static_cast<int>(vertices.size());
  if (delta.size() != r)
    throw std::invalid_argument("LowRankDiagonalSolver::Update: delta must have r entries");
  for (int v : vertices) CheckVertex(v, n, "LowRankDiagonalSolver::Update");
  if (r == 0) {
    vertices_.clear();
    delta_.resize(0);
    Z_.resize(0, 0);
    return true;
  }
  Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, r);
  for (int i = 0; i < r; ++i) U(vertices[i], i) = 1.0;
  Eigen::MatrixXd Z;
  base.Solve(U, &Z);
  Eigen::MatrixXd capacitance = Eigen::MatrixXd::Identity(r, r);
  for (int i = 0; i < r; ++i) capacitance.row(i) += delta[i] * Z.row(vertices[i]);
  Eigen::PartialPivLU<Eigen::MatrixXd> lu(capacitance);
  if (!(lu.rcond() > kSingularPivot)) {
    if (error) *error = "the edited position system is singular (a scan part without a marker)";
    return false;
  }
  vertices_ = vertices;
  delta_ = delta;
  Z_ = std::move(Z);
  capacitance_ = std::move(lu);
  return true;
}

void LowRankDiagonalSolver::Solve(const SparseCholesky& base, const Eigen::MatrixXd& B,
                                  Eigen::MatrixXd* X) const {
  base.Solve(B, X);
  const int r = rank();
  if (r == 0) return;
  Eigen::MatrixXd T(r, X->cols());
  for (int i = 0; i < r; ++i) T.row(i) = delta_[i] * X->row(vertices_[i]);
  X->noalias() -= Z_ * capacitance_.solve(T);
}

bool EditedHarmonicBasis(const Eigen::SparseMatrix<double>& L, const HarmonicBase& base,
                         const std::vector<int>& markers, Eigen::MatrixXd* H, std::string* error) {
  const int n = static_cast<int>(L.rows());
  const int K = static_cast<int>(markers.size());
  std::vector<int> base_column(n, -1);
  for (size_t k = 0; k < base.markers.size(); ++k) {
    CheckVertex(base.markers[k], n, "EditedHarmonicBasis");
    base_column[base.markers[k]] = static_cast<int>(k);
  }
  std::vector<char> is_marker(n, 0);
  for (int v : markers) {
    CheckVertex(v, n, "EditedHarmonicBasis");
    is_marker[v] = 1;
  }
  // Base columns whose marker is gone, and new markers the base had free.
  std::vector<int> removed_columns, added_markers, added_vertices;
  for (size_t k = 0; k < base.markers.size(); ++k)
    if (!is_marker[base.markers[k]]) removed_columns.push_back(static_cast<int>(k));
  for (int j = 0; j < K; ++j)
    if (base_column[markers[j]] < 0) {
      added_markers.push_back(j);
      added_vertices.push_back(markers[j]);
    }
  if (!added_vertices.empty() && !base.factor)
    throw std::invalid_argument("EditedHarmonicBasis: the base has no free-vertex factor");

  // The kept markers' part: their base columns.
  H->setZero(n, K);
  for (int j = 0; j < K; ++j)
    if (base_column[markers[j]] >= 0) H->col(j) = base.H.col(base_column[markers[j]]);

  const int nr = static_cast<int>(removed_columns.size());
  const int na = static_cast<int>(added_vertices.size());
  if (nr + na > 0) {
    // The correction fields: the removed markers' base columns, then the added ones' G_a.
    Eigen::MatrixXd B(n, nr + na);
    for (int i = 0; i < nr; ++i) B.col(i) = base.H.col(removed_columns[i]);
    if (na > 0) GreenColumns(base, added_vertices, nr, &B);
    // Their coefficients: harmonic at the removed vertices, prescribed at the added ones.
    Eigen::MatrixXd system(nr + na, nr + na), rhs(nr + na, K);
    for (int i = 0; i < nr; ++i) {
      const int v = base.markers[removed_columns[i]];
      system.row(i) = LaplacianRowTimes(L, v, B);
      rhs.row(i) = -LaplacianRowTimes(L, v, *H);
    }
    for (int i = 0; i < na; ++i) {
      system.row(nr + i) = B.row(added_vertices[i]);
      rhs.row(nr + i) = -H->row(added_vertices[i]);
      rhs(nr + i, added_markers[i]) += 1.0;
    }
    Eigen::FullPivLU<Eigen::MatrixXd> lu(system);
    lu.setThreshold(kSingularPivot);
    if (!lu.isInvertible()) {
      if (error) *error = "the edited harmonic system is singular (a scan part without a marker)";
      return false;
    }
    H->noalias() += B * lu.solve(rhs);
  }
  // The Dirichlet rows exactly.
  for (int j = 0; j < K; ++j) {
    H->row(markers[j]).setZero();
    (*H)(markers[j], j) = 1.0;
  }
  return true;
}

}  // namespace mvcap
