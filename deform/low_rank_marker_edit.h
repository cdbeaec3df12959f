#pragma once
/// Marker-set edits of a precomputed guided deformation at the cost of what they change: both of
/// its systems are solved with the factors of the base marker set (the one of the last full
/// precompute) plus a small dense correction for the r vertices whose marker role changed.
///
/// Position system S = LᵀL + Σ_k w_k² e_{m_k} e_{m_k}ᵀ (#V x #V). A new marker set changes S0
/// only on the diagonal entries of the changed vertices: S = S0 + U C Uᵀ, U the r unit columns,
/// C the diagonal change (new w² minus old). Woodbury: S⁻¹ B = Y - Z (I + C UᵀZ)⁻¹ C Uᵀ Y, with
/// Y = S0⁻¹ B and Z = S0⁻¹ U (r solves with the base factor, once per edit).
///
/// Harmonic basis (L h = 0 off the markers, h = e_k on marker k's vertex). Against the base
/// markers M0 and the factor of L restricted to the base's free vertices F0: a marker removed
/// (r in M0) becomes an unknown value μ_r with L h = 0 required at r; a marker added (a in F0)
/// becomes a Lagrange multiplier λ_a (the residual allowed at a) with h(a) prescribed. Every
/// such field is h = H0 g + Σ_r μ_r H0_r + Σ_a λ_a G_a, with H0 the base basis (#V x K0), g the
/// kept markers' values and G_a = L_F0F0⁻¹ e_a (zero on M0): one (|R| + |A|)-square dense system
/// per edit, solved for all K columns at once. Both are exact up to rounding (no penalty, no
/// truncation).

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

#include "deform/sparse_cholesky.h"

namespace mvcap {

/// Solves (S0 + U C Uᵀ) X = B with a factor of S0, U unit columns (Woodbury).
class LowRankDiagonalSolver {
 public:
  /// vertices: the r distinct changed rows (indices into 0..n-1); delta: their change of the
  /// diagonal, r entries. r = 0 makes Solve the base solve. Returns false with one line when the
  /// updated matrix is singular (its capacitance matrix has no usable inverse). Throws
  /// std::invalid_argument on mismatched sizes or indices out of range.
  bool Update(const SparseCholesky& base, const std::vector<int>& vertices,
              const Eigen::VectorXd& delta, std::string* error);

  /// X = (S0 + U C Uᵀ)⁻¹ B for B of n rows; base is the factor Update was given.
  void Solve(const SparseCholesky& base, const Eigen::MatrixXd& B, Eigen::MatrixXd* X) const;

  /// The number of changed diagonal entries, r.
  int rank() const { return static_cast<int>(vertices_.size()); }

 private:
  std::vector<int> vertices_;
  Eigen::VectorXd delta_;
  Eigen::MatrixXd Z_;                                 // S0⁻¹ U, n x r
  Eigen::PartialPivLU<Eigen::MatrixXd> capacitance_;  // I + C UᵀZ, r x r
};

/// What the edited harmonic basis starts from: the base markers, their basis and the factor of
/// the Laplacian restricted to the base's free vertices.
struct HarmonicBase {
  std::vector<int> markers;     ///< K0 scan vertices of the base basis' columns
  Eigen::MatrixXd H;            ///< base basis, #V x K0
  std::vector<int> free_index;  ///< #V: row of the vertex in the free block, -1 on a marker
  const SparseCholesky* factor = nullptr;  ///< of L_F0F0 (nullptr when every vertex is a marker)
};

/// The harmonic basis (#V x K, column k is 1 at markers[k], 0 at the other markers, harmonic
/// elsewhere) of a new set of K distinct marker vertices from the base's, with L the #V x #V
/// cotangent Laplacian (symmetric). Returns false with one line when the new set leaves the
/// system singular (a scan component without a marker). Throws std::invalid_argument on an
/// index out of range or a base without its factor.
bool EditedHarmonicBasis(const Eigen::SparseMatrix<double>& L, const HarmonicBase& base,
                         const std::vector<int>& markers, Eigen::MatrixXd* H, std::string* error);

}  // namespace mvcap
