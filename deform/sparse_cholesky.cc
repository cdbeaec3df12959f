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

#include "deform/internal/streamed_array.h"
#include "deform/internal/supernodal_solve.h"

namespace mvcap {

using internal::InvertDiagonalBlocks;
using internal::SupernodalSolve3InPlace;

struct SparseCholesky::Impl {
  mutable std::vector<double> interleaved;     // n x 3 row-major work array for the own solve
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
      best = std::min(best,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
}

// CHOLMOD's settings for `options`: supernodal or simplicial (LL' unless simplicial), the
// fill-reducing ordering, postordering, and the supernodal relaxation.
void ConfigureCholmod(const SparseCholesky::Options& options, cholmod_common* common) {
  using Kind = SparseCholesky::Kind;
  using Ordering = SparseCholesky::Ordering;
  cholmod_common& c = *common;
  switch (options.kind) {
    case Kind::kAuto:
      c.supernodal = CHOLMOD_AUTO;
      break;
    case Kind::kSimplicial:
      c.supernodal = CHOLMOD_SIMPLICIAL;
      break;
    case Kind::kSupernodal:
      c.supernodal = CHOLMOD_SUPERNODAL;
      break;
  }
  c.final_ll = (options.kind == Kind::kSimplicial) ? 0 : 1;
  switch (options.ordering) {
    case Ordering::kAuto:
      c.nmethods = 0;
      break;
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
}

// A CHOLMOD view (stype = -1: the lower triangle is stored) of the compressed lower triangle
// `A`, sharing its arrays: `A` must outlive the view and stay unchanged.
cholmod_sparse LowerTriangleView(Eigen::SparseMatrix<double>* lower) {
  Eigen::SparseMatrix<double>& A = *lower;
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
  return view;
}

// LDL' does not stop at negative or tiny pivots: false with the pivot in `error` when an entry
// of D (the first entry of each column of a simplicial LDL' factor) is not above 1e-13 times
// the largest.
bool CheckLdlPivots(const cholmod_factor& factor, std::string* error) {
  const cholmod_factor* L = &factor;
  const int* Lp = static_cast<const int*>(L->p);
  const double* Lx = static_cast<const double*>(L->x);
  double dmax = 0.0;
  for (size_t j = 0; j < L->n; ++j) dmax = std::max(dmax, Lx[Lp[j]]);
  for (size_t j = 0; j < L->n; ++j)
    if (!(Lx[Lp[j]] > 1e-13 * dmax)) {
      *error = "matrix is not positive definite (pivot " + std::to_string(j) + " of " +
               std::to_string(L->n) + " is " + std::to_string(Lx[Lp[j]]) + ")";
      return false;
    }
  return true;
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
  ConfigureCholmod(options, &c);
  // Lower triangle as a CHOLMOD view (stype = -1) of a compressed copy.
  Eigen::SparseMatrix<double> A = A_in.triangularView<Eigen::Lower>();
  A.makeCompressed();
  cholmod_sparse view = LowerTriangleView(&A);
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
  if (!L->is_super && !L->is_ll && !CheckLdlPivots(*L, error)) {
    cholmod_free_factor(&L, &c);
    return false;
  }
  impl_->factor = L;
  impl_->n = static_cast<int>(A.rows());
  if (L->is_super && L->is_ll) {
    InvertDiagonalBlocks(L);
    // Into streamed memory (deform/internal/streamed_array.h); CHOLMOD frees L->x with std::free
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
    case CHOLMOD_NATURAL:
      return "natural";
    case CHOLMOD_GIVEN:
      return "given";
    case CHOLMOD_AMD:
      return "amd";
    case CHOLMOD_METIS:
      return "metis";
    case CHOLMOD_NESDIS:
      return "nesdis";
    case CHOLMOD_COLAMD:
      return "colamd";
    default:
      return "other";
  }
}

}  // namespace mvcap
