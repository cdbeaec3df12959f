#include "deform/internal/supernodal_solve.h"

#include <Eigen/Core>

namespace mvcap {
namespace internal {
namespace {

// Four doubles in a vector register (GCC/Clang vector extensions: AVX2 with the x86-64-v3
// clone, two SSE2 halves otherwise), and unaligned loads of four factor entries widened to
// double. Explicit vectors, because the products' sums may not be reassociated by the compiler.
// The helpers below are always inlined into the clones, so passing vectors by value changes no
// ABI (GCC warns that it would without AVX).
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double V4 __attribute__((vector_size(32)));
typedef double V4Unaligned __attribute__((vector_size(32), __may_alias__, __aligned__(1)));
typedef float F4Unaligned __attribute__((vector_size(16), __may_alias__, __aligned__(1)));

__attribute__((always_inline)) inline V4 Load4(const double* p) {
  return *reinterpret_cast<const V4Unaligned*>(p);
}
__attribute__((always_inline)) inline V4 Load4(const float* p) {
  return __builtin_convertvector(*reinterpret_cast<const F4Unaligned*>(p), V4);
}
__attribute__((always_inline)) inline void Store4(double* p, V4 v) {
  *reinterpret_cast<V4Unaligned*>(p) = v;
}
__attribute__((always_inline)) inline double Sum(V4 v) { return (v[0] + v[1]) + (v[2] + v[3]); }

// The backward pass's product for C consecutive columns of a supernode's block (c: the first,
// column-major with nsrow rows; zero above row j, its first column's index): for each column l,
// the dot products of rows j..nsrow with the three work columns w, stored as y[3 l + 0..2].
template <int C, typename T>
__attribute__((always_inline)) inline void TransposedColumnsTimes(const T* c, int nsrow, int j,
                                                                  const double* w0,
                                                                  const double* w1,
                                                                  const double* w2, double* y) {
  V4 acc[C][3];
  for (int l = 0; l < C; ++l) acc[l][0] = acc[l][1] = acc[l][2] = V4{0, 0, 0, 0};
  int i = j;
  for (; i + 4 <= nsrow; i += 4) {
    const V4 e0 = Load4(w0 + i), e1 = Load4(w1 + i), e2 = Load4(w2 + i);
    for (int l = 0; l < C; ++l) {
      const V4 xl = Load4(c + static_cast<long>(l) * nsrow + i);
      acc[l][0] += xl * e0;
      acc[l][1] += xl * e1;
      acc[l][2] += xl * e2;
    }
  }
  double r[C][3];
  for (int l = 0; l < C; ++l)
    for (int k = 0; k < 3; ++k) r[l][k] = Sum(acc[l][k]);
  for (; i < nsrow; ++i)
    for (int l = 0; l < C; ++l) {
      const double xl = c[static_cast<long>(l) * nsrow + i];
      r[l][0] += xl * w0[i];
      r[l][1] += xl * w1[i];
      r[l][2] += xl * w2[i];
    }
  for (int l = 0; l < C; ++l)
    for (int k = 0; k < 3; ++k) y[3 * l + k] = r[l][k];
}

// Copies a supernode's diagonal rows k1 .. k1 + nscol - 1 of Y (n x 3 row-major) into the
// three work columns.
__attribute__((always_inline)) inline void GatherDiagonalRows(const double* Y, int k1, int nscol,
                                                              double* __restrict w0,
                                                              double* __restrict w1,
                                                              double* __restrict w2) {
  for (int i = 0; i < nscol; ++i) {
    const double* y = Y + 3L * (k1 + i);
    w0[i] = y[0];
    w1[i] = y[1];
    w2[i] = y[2];
  }
}

// Supernodal solve with 3 right-hand sides interleaved (Y is n x 3 row-major, already permuted):
// forward L y = b, then backward L' x = y, in place. Each supernode's block (nsrow x nscol,
// column-major) holds, after InvertDiagonalBlocks, [D⁻¹; G] with D the supernode's lower
// triangular diagonal block and G = L_below D⁻¹ instead of L's [D; L_below]. Then
//   forward:   y_d <- D⁻¹ y_d,  y_below <- y_below - G y_d(old)      (one product with the block)
//   backward:  x_d <- D⁻ᵀ y_d - Gᵀ x_below                            (one product with its
//   transpose)
// so both passes are dense matrix-vector products with no triangular recurrence and no
// division: they vectorize whatever the supernode's width. The supernode's rows of Y are
// gathered into contiguous work columns and scattered back once per supernode.
// x is the transformed factor (double, or its float copy: T = float loads half the bytes; every
// product and sum is formed in double).
template <typename T>
__attribute__((always_inline)) inline void SupernodalSolve3InPlaceImpl(const cholmod_factor* L,
                                                                       const T* x, double* Y,
                                                                       std::vector<double>* work) {
  const int nsuper = static_cast<int>(L->nsuper);
  const int* super = static_cast<const int*>(L->super);
  const int* pi = static_cast<const int*>(L->pi);
  const int* px = static_cast<const int*>(L->px);
  const int* s = static_cast<const int*>(L->s);
  size_t stride = 8;
  for (int k = 0; k < nsuper; ++k)
    stride = std::max(stride, static_cast<size_t>(pi[k + 1] - pi[k]));
  if (work->size() < 6 * stride) work->assign(6 * stride, 0.0);
  double* __restrict w0 = work->data();  // inputs: the supernode's rows of the 3 columns
  double* __restrict w1 = w0 + stride;
  double* __restrict w2 = w1 + stride;
  double* __restrict o0 = w2 + stride;  // forward: the block times w
  double* __restrict o1 = o0 + stride;
  double* __restrict o2 = o1 + stride;
  for (int k = 0; k < nsuper; ++k) {
    const int k1 = super[k], nscol = super[k + 1] - k1;
    const int* rows = s + pi[k];
    const int nsrow = pi[k + 1] - pi[k];
    const T* __restrict block = x + px[k];
    GatherDiagonalRows(Y, k1, nscol, w0, w1, w2);
    std::fill(o0, o0 + nsrow, 0.0);
    std::fill(o1, o1 + nsrow, 0.0);
    std::fill(o2, o2 + nsrow, 0.0);
    // o = block * w, four columns at a time; column j is zero above row j.
    int j = 0;
    for (; j + 4 <= nscol; j += 4) {
      const T* c0 = block + static_cast<long>(j) * nsrow;
      const T* c1 = c0 + nsrow;
      const T* c2 = c1 + nsrow;
      const T* c3 = c2 + nsrow;
      const double a0 = w0[j], a1 = w0[j + 1], a2 = w0[j + 2], a3 = w0[j + 3];
      const double b0 = w1[j], b1 = w1[j + 1], b2 = w1[j + 2], b3 = w1[j + 3];
      const double d0 = w2[j], d1 = w2[j + 1], d2 = w2[j + 2], d3 = w2[j + 3];
      int i = j;
      for (; i + 4 <= nsrow; i += 4) {
        const V4 x0 = Load4(c0 + i), x1 = Load4(c1 + i), x2 = Load4(c2 + i), x3 = Load4(c3 + i);
        Store4(o0 + i, Load4(o0 + i) + (x0 * a0 + x1 * a1) + (x2 * a2 + x3 * a3));
        Store4(o1 + i, Load4(o1 + i) + (x0 * b0 + x1 * b1) + (x2 * b2 + x3 * b3));
        Store4(o2 + i, Load4(o2 + i) + (x0 * d0 + x1 * d1) + (x2 * d2 + x3 * d3));
      }
      for (; i < nsrow; ++i) {
        const double x0 = c0[i], x1 = c1[i], x2 = c2[i], x3 = c3[i];
        o0[i] += (x0 * a0 + x1 * a1) + (x2 * a2 + x3 * a3);
        o1[i] += (x0 * b0 + x1 * b1) + (x2 * b2 + x3 * b3);
        o2[i] += (x0 * d0 + x1 * d1) + (x2 * d2 + x3 * d3);
      }
    }
    for (; j < nscol; ++j) {
      const T* c0 = block + static_cast<long>(j) * nsrow;
      const double a0 = w0[j], b0 = w1[j], d0 = w2[j];
      for (int i = j; i < nsrow; ++i) {
        o0[i] += c0[i] * a0;
        o1[i] += c0[i] * b0;
        o2[i] += c0[i] * d0;
      }
    }
    for (int i = 0; i < nscol; ++i) {
      double* y = Y + 3L * (k1 + i);
      y[0] = o0[i];
      y[1] = o1[i];
      y[2] = o2[i];
    }
    for (int i = nscol; i < nsrow; ++i) {
      double* y = Y + 3L * rows[i];
      y[0] -= o0[i];
      y[1] -= o1[i];
      y[2] -= o2[i];
    }
  }
  for (int k = nsuper - 1; k >= 0; --k) {
    const int k1 = super[k], nscol = super[k + 1] - k1;
    const int* rows = s + pi[k];
    const int nsrow = pi[k + 1] - pi[k];
    const T* __restrict block = x + px[k];
    // w = [y_d; -x_below]
    GatherDiagonalRows(Y, k1, nscol, w0, w1, w2);
    for (int i = nscol; i < nsrow; ++i) {
      const double* y = Y + 3L * rows[i];
      w0[i] = -y[0];
      w1[i] = -y[1];
      w2[i] = -y[2];
    }
    // x_d = blockᵀ w, two columns at a time (six vector accumulators).
    int j = 0;
    for (; j + 2 <= nscol; j += 2)
      TransposedColumnsTimes<2>(block + static_cast<long>(j) * nsrow, nsrow, j, w0, w1, w2,
                                Y + 3L * (k1 + j));
    if (j < nscol)
      TransposedColumnsTimes<1>(block + static_cast<long>(j) * nsrow, nsrow, j, w0, w1, w2,
                                Y + 3L * (k1 + j));
  }
}

}  // namespace

// Replaces every supernode's block [D; L_below] of a supernodal LL' factor by [D⁻¹; L_below D⁻¹]
// (D⁻¹ lower triangular, zeros above its diagonal), the form SupernodalSolve3InPlace reads.
// The factor is then only valid for that solve, not for CHOLMOD's.
void InvertDiagonalBlocks(cholmod_factor* L) {
  const int* super = static_cast<const int*>(L->super);
  const int* pi = static_cast<const int*>(L->pi);
  const int* px = static_cast<const int*>(L->px);
  double* x = static_cast<double*>(L->x);
  for (size_t k = 0; k < L->nsuper; ++k) {
    const int nscol = super[k + 1] - super[k], nsrow = pi[k + 1] - pi[k];
    Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> block(x + px[k], nsrow, nscol,
                                                               Eigen::OuterStride<>(nsrow));
    const auto D = block.topRows(nscol).triangularView<Eigen::Lower>();
    if (nsrow > nscol) D.solveInPlace<Eigen::OnTheRight>(block.bottomRows(nsrow - nscol));
    Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(nscol, nscol);
    D.solveInPlace(inverse);
    block.topRows(nscol) = inverse.triangularView<Eigen::Lower>();
  }
}

// Compiled for AVX2+FMA as well as the baseline; the loader picks the clone the CPU runs.
__attribute__((target_clones("arch=x86-64-v3", "default"))) void SupernodalSolve3InPlace(
    const cholmod_factor* L, const double* x, double* Y, std::vector<double>* work) {
  SupernodalSolve3InPlaceImpl(L, x, Y, work);
}

__attribute__((target_clones("arch=x86-64-v3", "default"))) void SupernodalSolve3InPlace(
    const cholmod_factor* L, const float* x, double* Y, std::vector<double>* work) {
  SupernodalSolve3InPlaceImpl(L, x, Y, work);
}

}  // namespace internal
}  // namespace mvcap
