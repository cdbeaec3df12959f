#pragma once
/// SparseCholesky's own supernodal solve with three right-hand sides (deform/sparse_cholesky.cc):
/// the factor's diagonal blocks inverted once, then both passes as dense, vectorized products.
/// Internal to deform/: not installed, and no caller outside the module needs it.

#include <cholmod.h>

#include <vector>

namespace mvcap {
namespace internal {

/// Replaces every supernode's block [D; L_below] of a supernodal LL' factor by
/// [D⁻¹; L_below D⁻¹] (D⁻¹ lower triangular, zeros above its diagonal), the form
/// SupernodalSolve3InPlace reads. The factor is then only valid for that solve, not for CHOLMOD's.
void InvertDiagonalBlocks(cholmod_factor* L);

/// Solves L L' X = Y in place for Y (n x 3 row-major, already permuted) with the factor `L`
/// after InvertDiagonalBlocks; `x` is its values (L->x, or their float copy: every product and
/// sum is formed in double). `work` is resized to 6 columns of the largest supernode. Compiled
/// for AVX2+FMA as well as the baseline; the loader picks the clone the CPU runs.
void SupernodalSolve3InPlace(const cholmod_factor* L, const double* x, double* Y,
                             std::vector<double>* work);
void SupernodalSolve3InPlace(const cholmod_factor* L, const float* x, double* Y,
                             std::vector<double>* work);

}  // namespace internal
}  // namespace mvcap
