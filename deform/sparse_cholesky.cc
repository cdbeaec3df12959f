#include "deform/sparse_cholesky.h"

#include <cholmod.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <random>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace mvcap {

namespace {

// Dot products of one factor column segment a[0, n) with the three right-hand-side columns
// w0, w1, w2: four partial sums per column so the loop vectorizes without reassociating flags.
// The factor's entries (T: double or float) are widened to double.
template <typename T>
__attribute__((always_inline)) inline void Dot3(const T* a, const double* w0, const double* w1,
                                                const double* w2, int n, double* s0, double* s1,
                                                double* s2) {
  double a0[4] = {0, 0, 0, 0}, a1[4] = {0, 0, 0, 0}, a2[4] = {0, 0, 0, 0};
  int i = 0;
  for (; i + 4 <= n; i += 4)
    for (int l = 0; l < 4; ++l) {
      a0[l] += a[i + l] * w0[i + l];
      a1[l] += a[i + l] * w1[i + l];
      a2[l] += a[i + l] * w2[i + l];
    }
  double r0 = (a0[0] + a0[1]) + (a0[2] + a0[3]);
  double r1 = (a1[0] + a1[1]) + (a1[2] + a1[3]);
  double r2 = (a2[0] + a2[1]) + (a2[2] + a2[3]);
  for (; i < n; ++i) {
    r0 += a[i] * w0[i];
    r1 += a[i] * w1[i];
    r2 += a[i] * w2[i];
  }
  *s0 = r0;
  *s1 = r1;
  *s2 = r2;
}

// Supernodal LL' solve with 3 right-hand sides interleaved (Y is n x 3 row-major, already
// permuted): forward L y = b, then backward L' x = y, in place. Each supernode is handled
// densely: its rows of Y are gathered into three contiguous work columns (w, length nsrow), the
// supernode's column-major block is applied with contiguous axpys (forward) and dot products
// (backward), and the rows are scattered back once per supernode instead of once per non-zero.
// x is the factor's values (L->x, or a single-precision copy of them: T = float loads half the
// bytes, and every product and sum is still formed in double).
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
  // Three work columns of the largest supernode's rows, then 3 dot products per column.
  if (work->size() < 6 * stride) work->assign(6 * stride, 0.0);
  double* w0 = work->data();
  double* w1 = w0 + stride;
  double* w2 = w1 + stride;
  for (int k = 0; k < nsuper; ++k) {
    const int k1 = super[k], nscol = super[k + 1] - k1;
    const int* rows = s + pi[k];
    const int nsrow = pi[k + 1] - pi[k];
    const T* block = x + px[k];
    for (int i = 0; i < nscol; ++i) {
      const double* y = Y + 3L * (k1 + i);
      w0[i] = y[0];
      w1[i] = y[1];
      w2[i] = y[2];
    }
    for (int i = nscol; i < nsrow; ++i) w0[i] = w1[i] = w2[i] = 0.0;
    // Forward: the triangular diagonal block column by column, then the rows below it in
    // blocks of four columns (each work entry is loaded and stored once per four columns).
    for (int j = 0; j < nscol; ++j) {
      const T* col = block + static_cast<long>(j) * nsrow;
      const double inv = 1.0 / col[j];
      const double v0 = (w0[j] *= inv), v1 = (w1[j] *= inv), v2 = (w2[j] *= inv);
      for (int i = j + 1; i < nscol; ++i) {
        w0[i] -= col[i] * v0;
        w1[i] -= col[i] * v1;
        w2[i] -= col[i] * v2;
      }
    }
    int j = 0;
    for (; j + 4 <= nscol; j += 4) {
      const T* c0 = block + static_cast<long>(j) * nsrow;
      const T* c1 = c0 + nsrow;
      const T* c2 = c1 + nsrow;
      const T* c3 = c2 + nsrow;
      const double a0 = w0[j], a1 = w0[j + 1], a2 = w0[j + 2], a3 = w0[j + 3];
      const double b0 = w1[j], b1 = w1[j + 1], b2 = w1[j + 2], b3 = w1[j + 3];
      const double d0 = w2[j], d1 = w2[j + 1], d2 = w2[j + 2], d3 = w2[j + 3];
      for (int i = nscol; i < nsrow; ++i) {
        w0[i] -= c0[i] * a0 + c1[i] * a1 + c2[i] * a2 + c3[i] * a3;
        w1[i] -= c0[i] * b0 + c1[i] * b1 + c2[i] * b2 + c3[i] * b3;
        w2[i] -= c0[i] * d0 + c1[i] * d1 + c2[i] * d2 + c3[i] * d3;
      }
    }
    for (; j < nscol; ++j) {
      const T* col = block + static_cast<long>(j) * nsrow;
      const double v0 = w0[j], v1 = w1[j], v2 = w2[j];
      for (int i = nscol; i < nsrow; ++i) {
        w0[i] -= col[i] * v0;
        w1[i] -= col[i] * v1;
        w2[i] -= col[i] * v2;
      }
    }
    for (int i = 0; i < nscol; ++i) {
      double* y = Y + 3L * (k1 + i);
      y[0] = w0[i];
      y[1] = w1[i];
      y[2] = w2[i];
    }
    for (int i = nscol; i < nsrow; ++i) {
      double* y = Y + 3L * rows[i];
      y[0] += w0[i];
      y[1] += w1[i];
      y[2] += w2[i];
    }
  }
  double* s0 = w2 + stride;  // 3 dot products per supernode column
  for (int k = nsuper - 1; k >= 0; --k) {
    const int k1 = super[k], nscol = super[k + 1] - k1;
    const int* rows = s + pi[k];
    const int nsrow = pi[k + 1] - pi[k];
    const T* block = x + px[k];
    for (int i = 0; i < nscol; ++i) {
      const double* y = Y + 3L * (k1 + i);
      w0[i] = y[0];
      w1[i] = y[1];
      w2[i] = y[2];
    }
    for (int i = nscol; i < nsrow; ++i) {
      const double* y = Y + 3L * rows[i];
      w0[i] = y[0];
      w1[i] = y[1];
      w2[i] = y[2];
    }
    // Backward: the rows below the diagonal block first, as dot products in blocks of four
    // columns, then the triangular diagonal block from its last column up.
    const int off = nsrow - nscol;
    const double* u0 = w0 + nscol;
    const double* u1 = w1 + nscol;
    const double* u2 = w2 + nscol;
    int j = 0;
    for (; j + 4 <= nscol; j += 4) {
      const T* c0 = block + static_cast<long>(j) * nsrow + nscol;
      const T* c1 = c0 + nsrow;
      const T* c2 = c1 + nsrow;
      const T* c3 = c2 + nsrow;
      double acc[4][3] = {};
      for (int i = 0; i < off; ++i) {
        const double e0 = u0[i], e1 = u1[i], e2 = u2[i];
        acc[0][0] += c0[i] * e0;
        acc[0][1] += c0[i] * e1;
        acc[0][2] += c0[i] * e2;
        acc[1][0] += c1[i] * e0;
        acc[1][1] += c1[i] * e1;
        acc[1][2] += c1[i] * e2;
        acc[2][0] += c2[i] * e0;
        acc[2][1] += c2[i] * e1;
        acc[2][2] += c2[i] * e2;
        acc[3][0] += c3[i] * e0;
        acc[3][1] += c3[i] * e1;
        acc[3][2] += c3[i] * e2;
      }
      for (int l = 0; l < 4; ++l)
        for (int c = 0; c < 3; ++c) s0[3 * (j + l) + c] = acc[l][c];
    }
    for (; j < nscol; ++j) {
      const T* col = block + static_cast<long>(j) * nsrow + nscol;
      Dot3(col, u0, u1, u2, off, &s0[3 * j], &s0[3 * j + 1], &s0[3 * j + 2]);
    }
    for (int jj = nscol - 1; jj >= 0; --jj) {
      const T* col = block + static_cast<long>(jj) * nsrow;
      double d0 = s0[3 * jj], d1 = s0[3 * jj + 1], d2 = s0[3 * jj + 2];
      for (int i = jj + 1; i < nscol; ++i) {
        d0 += col[i] * w0[i];
        d1 += col[i] * w1[i];
        d2 += col[i] * w2[i];
      }
      const double inv = 1.0 / col[jj];
      w0[jj] = (w0[jj] - d0) * inv;
      w1[jj] = (w1[jj] - d1) * inv;
      w2[jj] = (w2[jj] - d2) * inv;
    }
    for (int i = 0; i < nscol; ++i) {
      double* y = Y + 3L * (k1 + i);
      y[0] = w0[i];
      y[1] = w1[i];
      y[2] = w2[i];
    }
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
  std::vector<float> x_float;  // single_precision_solve: L->x rounded to float, else empty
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
    x_float.clear();
    x_float.shrink_to_fit();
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
    if (coarse_s < fine_s) *this = std::move(other);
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
  if (options.single_precision_solve && L->is_super && L->is_ll) {
    const double* x = static_cast<const double*>(L->x);
    impl_->x_float.assign(x, x + L->xsize);
  }
  return true;
}

void SparseCholesky::Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X) const {
  if (!impl_->factor) throw std::invalid_argument("SparseCholesky::Solve: not factored");
  if (B.rows() != impl_->n)
    throw std::invalid_argument("SparseCholesky::Solve: right-hand side has the wrong row count");
  const cholmod_factor* F = impl_->factor;
  if (F->is_super && F->is_ll && B.cols() == 3) {
    // Own supernodal solve: permute into an interleaved array, solve in place, permute back.
    const int n = impl_->n;
    const int* perm = static_cast<const int*>(F->Perm);
    std::vector<double>& Y = impl_->interleaved;
    Y.resize(static_cast<size_t>(n) * 3);
    const double* b0 = B.col(0).data();
    const double* b1 = B.col(1).data();
    const double* b2 = B.col(2).data();
    for (int i = 0; i < n; ++i) {
      const int p = perm[i];
      Y[3 * i] = b0[p];
      Y[3 * i + 1] = b1[p];
      Y[3 * i + 2] = b2[p];
    }
    if (!impl_->x_float.empty())
      SupernodalSolve3InPlace(F, impl_->x_float.data(), Y.data(), &impl_->supernode_work);
    else
      SupernodalSolve3InPlace(F, static_cast<const double*>(F->x), Y.data(),
                              &impl_->supernode_work);
    X->resize(n, 3);
    double* x0 = X->col(0).data();
    double* x1 = X->col(1).data();
    double* x2 = X->col(2).data();
    for (int i = 0; i < n; ++i) {
      const int p = perm[i];
      x0[p] = Y[3 * i];
      x1[p] = Y[3 * i + 1];
      x2[p] = Y[3 * i + 2];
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
