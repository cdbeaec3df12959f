#include "deform/sparse_cholesky.h"

#include <cholmod.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "deform/streamed_array.h"

namespace mvcap {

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
    for (int i = 0; i < nscol; ++i) {
      const double* y = Y + 3L * (k1 + i);
      w0[i] = y[0];
      w1[i] = y[1];
      w2[i] = y[2];
    }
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
    for (int i = 0; i < nscol; ++i) {
      const double* y = Y + 3L * (k1 + i);
      w0[i] = y[0];
      w1[i] = y[1];
      w2[i] = y[2];
    }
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

}  // namespace

struct SparseCholesky::Impl {
  mutable std::vector<double> interleaved;  // n x 3 row-major work array for the own solve
  mutable std::vector<double> supernode_work;  // 3 columns of the largest supernode
  StreamedArray<float> x_float;  // single_precision_solve: L->x rounded to float, else empty
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  // Reused workspace for cholmod_solve2.
  mutable cholmod_dense* X = nullptr;
  mutable cholmod_dense* Y = nullptr;
  mutable cholmod_dense* E = nullptr;
  int n = 0;

  Impl() {
    cholmod_start(&common);
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Impl() {
    FreeAll();
    cholmod_finish(&common);
  }
  void FreeAll() {
    x_float = StreamedArray<float>();
    if (factor) cholmod_free_factor(&factor, &common);
    if (X) cholmod_free_dense(&X, &common);
    if (Y) cholmod_free_dense(&Y, &common);
    if (E) cholmod_free_dense(&E, &common);
  }
};

void SparseCholesky::Options::Check() const {
  if (relax_columns < 0 || !(relax_zeros >= 0 && relax_zeros < 1))
    throw std::invalid_argument("SparseCholesky::Options: relaxation out of range");
}

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;

namespace {

// Shortest 3-column solve of a seeded right-hand side by each factor, seconds, timed
// alternately (a, b, a, b, ...) so that a slow phase of the machine affects both alike.
void TimeThreeColumnSolves(const SparseCholesky& a, const SparseCholesky& b, double* a_s,
                           double* b_s) {
  Eigen::MatrixXd B(a.rows(), 3), X;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = uniform(rng);
  *a_s = *b_s = std::numeric_limits<double>::infinity();
  for (int r = 0; r < 6; ++r)
    for (int which = 0; which < 2; ++which) {
      const auto t0 = std::chrono::steady_clock::now();
      (which ? b : a).Solve(B, &X);
      double& best = which ? *b_s : *a_s;
      best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
}

}  // namespace

bool SparseCholesky::Factorize(const Eigen::SparseMatrix<double>& A_in, const Options& options,
                               std::string* error) {
  options.Check();
  if (options.autotune_relaxation && options.kind == Kind::kSupernodal) {
    Options fine = options;
    fine.autotune_relaxation = false;
    if (!Factorize(A_in, fine, error)) return false;
    Options coarse = fine;
    coarse.relax_columns = 32;
    coarse.relax_zeros = 0.1;
    SparseCholesky other;
    std::string other_error;
    if (!other.Factorize(A_in, coarse, &other_error)) return true;
    double fine_s = 0, coarse_s = 0;
    TimeThreeColumnSolves(*this, other, &fine_s, &coarse_s);
    if (coarse_s < 0.9 * fine_s) *this = std::move(other);
    return true;
  }
  if (A_in.rows() != A_in.cols())
    throw std::invalid_argument("SparseCholesky::Factorize: matrix is not square");
  impl_->FreeAll();
  cholmod_common& c = impl_->common;
  switch (options.kind) {
    case Kind::kAuto: c.supernodal = CHOLMOD_AUTO; break;
    case Kind::kSimplicial: c.supernodal = CHOLMOD_SIMPLICIAL; break;
    case Kind::kSupernodal: c.supernodal = CHOLMOD_SUPERNODAL; break;
  }
  c.final_ll = (options.kind == Kind::kSimplicial) ? 0 : 1;
  switch (options.ordering) {
    case Ordering::kAuto: c.nmethods = 0; break;
    case Ordering::kAmd:
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_AMD;
      break;
    case Ordering::kMetis:
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_METIS;
      break;
    case Ordering::kNatural:
      c.nmethods = 1;
      c.method[0].ordering = CHOLMOD_NATURAL;
      break;
  }
  c.postorder = 1;
  if (options.kind == Kind::kSupernodal) {
    // Fewer explicit zeros in the supernodes: the per-frame solve is bound by reading the
    // factor, so padding costs more than the BLAS-friendliness it buys in the factorization.
    c.nrelax[0] = options.relax_columns;
    c.nrelax[1] = options.relax_columns;
    c.nrelax[2] = options.relax_columns;
    c.zrelax[0] = options.relax_zeros;
    c.zrelax[1] = options.relax_zeros;
    c.zrelax[2] = options.relax_zeros;
  }
  // Lower triangle as a CHOLMOD view (stype = -1) of a compressed copy.
  Eigen::SparseMatrix<double> A = A_in.triangularView<Eigen::Lower>();
  A.makeCompressed();
  cholmod_sparse view;
  std::memset(&view, 0, sizeof(view));
  view.nrow = view.ncol = static_cast<size_t>(A.rows());
  view.nzmax = static_cast<size_t>(A.nonZeros());
  view.p = A.outerIndexPtr();
  view.i = A.innerIndexPtr();
  view.x = A.valuePtr();
  view.stype = -1;
  view.itype = CHOLMOD_INT;
  view.xtype = CHOLMOD_REAL;
  view.dtype = CHOLMOD_DOUBLE;
  view.sorted = 1;
  view.packed = 1;
  cholmod_factor* L = cholmod_analyze(&view, &c);
  if (!L) {
    *error = "CHOLMOD analyze failed (status " + std::to_string(c.status) + ")";
    return false;
  }
  cholmod_factorize(&view, L, &c);
  if (c.status == CHOLMOD_NOT_POSDEF || L->minor < L->n) {
    *error = "matrix is not positive definite (CHOLMOD stopped at column " +
             std::to_string(L->minor) + " of " + std::to_string(L->n) + ")";
    cholmod_free_factor(&L, &c);
    return false;
  }
  if (c.status != CHOLMOD_OK) {
    *error = "CHOLMOD factorize failed (status " + std::to_string(c.status) + ")";
    cholmod_free_factor(&L, &c);
    return false;
  }
  if (!L->is_super && !L->is_ll) {
    // LDL' does not stop at negative or tiny pivots: check D (the first entry of each column).
    const int* Lp = static_cast<const int*>(L->p);
    const double* Lx = static_cast<const double*>(L->x);
    double dmax = 0.0;
    for (size_t j = 0; j < L->n; ++j) dmax = std::max(dmax, Lx[Lp[j]]);
    for (size_t j = 0; j < L->n; ++j)
      if (!(Lx[Lp[j]] > 1e-13 * dmax)) {
        *error = "matrix is not positive definite (pivot " + std::to_string(j) + " of " +
                 std::to_string(L->n) + " is " + std::to_string(Lx[Lp[j]]) + ")";
        cholmod_free_factor(&L, &c);
        return false;
      }
  }
  impl_->factor = L;
  impl_->n = static_cast<int>(A.rows());
  if (L->is_super && L->is_ll) {
    InvertDiagonalBlocks(L);
    // Into streamed memory (deform/streamed_array.h); CHOLMOD frees L->x with std::free
    // (SuiteSparse's default free_func).
    void* values = AllocateStreamed(L->xsize * sizeof(double));
    std::memcpy(values, L->x, L->xsize * sizeof(double));
    cholmod_free(L->xsize, sizeof(double), L->x, &c);
    L->x = values;
  }
  if (options.single_precision_solve && L->is_super && L->is_ll) {
    const double* x = static_cast<const double*>(L->x);
    impl_->x_float = StreamedArray<float>(L->xsize);
    for (size_t i = 0; i < L->xsize; ++i) impl_->x_float[i] = static_cast<float>(x[i]);
  }
  return true;
}

void SparseCholesky::Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X) const {
  if (!impl_->factor) throw std::invalid_argument("SparseCholesky::Solve: not factored");
  if (B.rows() != impl_->n)
    throw std::invalid_argument("SparseCholesky::Solve: right-hand side has the wrong row count");
  const cholmod_factor* F = impl_->factor;
  if (F->is_super && F->is_ll) {
    // Own supernodal solve (the factor's blocks are inverted, CHOLMOD cannot solve with it):
    // three columns at a time, permuted into an interleaved array, solved in place, permuted
    // back; a last group of one or two columns is padded with zeros.
    const int n = impl_->n;
    const int* perm = static_cast<const int*>(F->Perm);
    std::vector<double>& Y = impl_->interleaved;
    Y.resize(static_cast<size_t>(n) * 3);
    X->resize(n, B.cols());
    for (Eigen::Index c0 = 0; c0 < B.cols(); c0 += 3) {
      const int m = static_cast<int>(std::min<Eigen::Index>(3, B.cols() - c0));
      for (int c = 0; c < 3; ++c) {
        if (c >= m) {
          for (int i = 0; i < n; ++i) Y[3 * i + c] = 0.0;
          continue;
        }
        const double* b = B.col(c0 + c).data();
        for (int i = 0; i < n; ++i) Y[3 * i + c] = b[perm[i]];
      }
      if (!impl_->x_float.empty() && B.cols() == 3)
        SupernodalSolve3InPlace(F, impl_->x_float.data(), Y.data(), &impl_->supernode_work);
      else
        SupernodalSolve3InPlace(F, static_cast<const double*>(F->x), Y.data(),
                                &impl_->supernode_work);
      for (int c = 0; c < m; ++c) {
        double* out = X->col(c0 + c).data();
        for (int i = 0; i < n; ++i) out[perm[i]] = Y[3 * i + c];
      }
    }
    return;
  }
  cholmod_dense b;
  std::memset(&b, 0, sizeof(b));
  b.nrow = static_cast<size_t>(B.rows());
  b.ncol = static_cast<size_t>(B.cols());
  b.nzmax = b.nrow * b.ncol;
  b.d = b.nrow;
  b.x = const_cast<double*>(B.data());
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  cholmod_common& c = impl_->common;
  if (!cholmod_solve2(CHOLMOD_A, impl_->factor, &b, nullptr, &impl_->X, nullptr, &impl_->Y,
                      &impl_->E, &c))
    throw std::runtime_error("CHOLMOD solve failed (status " + std::to_string(c.status) + ")");
  X->resize(B.rows(), B.cols());
  std::memcpy(X->data(), impl_->X->x, sizeof(double) * B.size());
}

bool SparseCholesky::factored() const { return impl_->factor != nullptr; }
int SparseCholesky::rows() const { return impl_->n; }
bool SparseCholesky::supernodal() const { return impl_->factor && impl_->factor->is_super; }
bool SparseCholesky::single_precision() const { return !impl_->x_float.empty(); }

long SparseCholesky::factor_nonzeros() const {
  const cholmod_factor* L = impl_->factor;
  if (!L) return 0;
  if (L->is_super) return static_cast<long>(L->xsize);
  long nnz = 0;
  const int* colcount = static_cast<const int*>(L->nz);
  for (size_t j = 0; j < L->n; ++j) nnz += colcount[j];
  return nnz;
}

long SparseCholesky::factor_bytes() const {
  const cholmod_factor* L = impl_->factor;
  if (!L) return 0;
  if (L->is_super)
    return static_cast<long>(L->xsize * sizeof(double) + L->ssize * sizeof(int) +
                             impl_->x_float.size() * sizeof(float));
  return factor_nonzeros() * static_cast<long>(sizeof(double) + sizeof(int));
}

std::string SparseCholesky::ordering_used() const {
  if (!impl_->factor) return "none";
  switch (impl_->factor->ordering) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "amd";
    case CHOLMOD_METIS: return "metis";
    case CHOLMOD_NESDIS: return "nesdis";
    case CHOLMOD_COLAMD: return "colamd";
    default: return "other";
  }
}

}  // namespace mvcap
