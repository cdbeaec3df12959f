#pragma once
/// A sparse Cholesky factorization (CHOLMOD from SuiteSparse) that solves many right-hand sides in
/// one pass over the factor. CHOLMOD stays out of this header.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>

namespace mvcap {

class SparseCholesky {
 public:
  enum class Ordering { kAuto, kAmd, kMetis, kNatural };
  enum class Kind { kAuto, kSimplicial, kSupernodal };

  struct Options {
    Ordering ordering = Ordering::kMetis;  ///< fill-reducing ordering (kAuto: CHOLMOD's choice)
    Kind kind = Kind::kSimplicial;         ///< simplicial LDL' or supernodal LL' (BLAS to factor)
    /// Supernodal amalgamation: supernodes of at most relax_columns columns are always merged,
    /// larger ones while the fraction of explicit zeros stays below relax_zeros (CHOLMOD's
    /// nrelax/zrelax, here the same for all sizes). Per-frame solves read the whole factor, so
    /// padding costs time there.
    int relax_columns = 4;
    double relax_zeros = 0.0;
    /// Supernodal only: also factor with coarse amalgamation (32 columns, 10% zeros), time
    /// 3-column solves of each (alternately, the shortest of six), and keep the coarse factor
    /// only when it solves at least 10% faster: it is larger (its padding), and on a busy
    /// machine the timings of two factors of the same speed differ by that much. Costs one more
    /// factorization and a few solves.
    bool autotune_relaxation = true;
    /// Supernodal LL' only (ignored otherwise): also keep the factor's values rounded to float
    /// (4 bytes per factor non-zero on top of the double factor) and read those in the 3-column
    /// Solve, which halves its memory traffic; products and sums stay in double. The forward
    /// error grows to about cond(A) * 6e-8 * |X| (double: cond(A) * 1e-16 * |X|), so use it to
    /// solve for a correction (a residual of a good predictor, see GuidedDeformation's
    /// mixed_precision), not for X itself. Solves with other column counts use the double
    /// factor. The relaxation autotuning times the float solve when this is set.
    bool single_precision_solve = false;
    /// Throws std::invalid_argument on a negative relaxation.
    void Check() const;
  };

  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Factors the symmetric positive definite n x n matrix A (only its lower triangle is read).
  /// Returns false with a message when A is not positive definite (e.g. a component of the mesh
  /// without constraints). Throws std::invalid_argument when A is not square.
  bool Factorize(const Eigen::SparseMatrix<double>& A, const Options& options, std::string* error);

  /// Solves A X = B for all m columns of B (n x m). Simplicial: CHOLMOD, one forward and one
  /// backward pass over the factor for all columns. Supernodal LL': the factor's diagonal blocks
  /// are stored inverted (see sparse_cholesky.cc), and each group of 3 columns takes one forward
  /// and one backward pass of dense block products (for m = 3 with single_precision_solve: over
  /// the float copy). Reuses its workspace between calls (not thread-safe on one object). Throws
  /// std::invalid_argument if not factored or B has the wrong row count.
  void Solve(const Eigen::MatrixXd& B, Eigen::MatrixXd* X) const;

  bool factored() const;
  int rows() const;
  /// Non-zeros stored in the factor (supernodal: including the dense blocks' padding).
  long factor_nonzeros() const;
  bool supernodal() const;
  /// The 3-column Solve reads a single-precision copy of the factor (single_precision_solve on
  /// a supernodal LL' factor).
  bool single_precision() const;
  /// "metis", "amd", "natural", ... : the ordering CHOLMOD used.
  std::string ordering_used() const;
  /// Approximate bytes of the factor (with its float copy, if any).
  long factor_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvcap
