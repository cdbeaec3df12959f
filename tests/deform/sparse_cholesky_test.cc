#include "deform/sparse_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "deform/laplacian.h"
#include "tests/deform/test_meshes.h"

namespace mvcap {
namespace {

// LᵀL + W of an icosphere: the matrix guided deformation factors.
Eigen::SparseMatrix<double> TestMatrix() {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  testing::MakeIcosphere(1.0, 3, &V, &F);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F);
  Eigen::SparseMatrix<double> M = L * L;
  for (int k = 0; k < 20; ++k) M.coeffRef(k * 31, k * 31) += 4.0;
  return M;
}

TEST(SparseCholesky, AllKindsAndOrderingsSolveManyRightHandSides) {
  const Eigen::SparseMatrix<double> M = TestMatrix();
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  for (int cols : {1, 3, 7}) {
    Eigen::MatrixXd B(M.rows(), cols);
    for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = normal(rng);
    const Eigen::MatrixXd expected = Eigen::MatrixXd(M).ldlt().solve(B);
    for (auto kind : {SparseCholesky::Kind::kSimplicial, SparseCholesky::Kind::kSupernodal})
      for (auto ordering : {SparseCholesky::Ordering::kAmd, SparseCholesky::Ordering::kMetis,
                            SparseCholesky::Ordering::kNatural}) {
        SparseCholesky::Options options;
        options.kind = kind;
        options.ordering = ordering;
        SparseCholesky chol;
        std::string error;
        ASSERT_TRUE(chol.Factorize(M, options, &error)) << error;
        Eigen::MatrixXd X;
        chol.Solve(B, &X);
        // Relative to the solution; the matrix condition is ~1e7, double rounding.
        constexpr double kRelativeTolerance = 1e-7;
        EXPECT_LT((X - expected).norm() / expected.norm(), kRelativeTolerance)
            << "cols " << cols << " supernodal " << chol.supernodal() << " ordering "
            << chol.ordering_used();
        EXPECT_EQ(chol.supernodal(), kind == SparseCholesky::Kind::kSupernodal);
        EXPECT_GT(chol.factor_nonzeros(), M.rows());
      }
  }
}

// The float copy of a supernodal factor: the 3-column solve is accurate to the float rounding
// times the condition, other column counts use the double factor, and iterative refinement with
// the residual in double converges to the double solution.
TEST(SparseCholesky, SinglePrecisionSolveRefinesToDouble) {
  const Eigen::SparseMatrix<double> M = TestMatrix();
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd B(M.rows(), 3);
  for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = normal(rng);
  const Eigen::MatrixXd expected = Eigen::MatrixXd(M).ldlt().solve(B);
  SparseCholesky::Options options;
  options.kind = SparseCholesky::Kind::kSupernodal;
  options.autotune_relaxation = false;  // the same supernodes for both (the tuning times)
  SparseCholesky dbl, flt;
  std::string error;
  ASSERT_TRUE(dbl.Factorize(M, options, &error)) << error;
  options.single_precision_solve = true;
  ASSERT_TRUE(flt.Factorize(M, options, &error)) << error;
  EXPECT_FALSE(dbl.single_precision());
  EXPECT_TRUE(flt.single_precision());
  EXPECT_EQ(flt.factor_bytes(), dbl.factor_bytes() + 4 * dbl.factor_nonzeros());
  Eigen::MatrixXd X;
  flt.Solve(B, &X);
  const double first = (X - expected).norm() / expected.norm();
  Eigen::MatrixXd Xd;
  dbl.Solve(B, &Xd);
  const double double_error = (Xd - expected).norm() / expected.norm();
  // The bound is float rounding (6e-8) times the condition (~1e7); measured 9e-8, as the
  // solution is dominated by the smooth modes. The point: not double accuracy (measured
  // below 1e-11), and refinement recovers it.
  EXPECT_LT(first, 1e-4);
  EXPECT_GT(first, 100 * double_error);
  for (int step = 0; step < 8; ++step) {
    Eigen::MatrixXd D;
    flt.Solve(B - M * X, &D);
    X += D;
  }
  constexpr double kRelativeTolerance = 1e-7;  // as the double solve above
  EXPECT_LT((X - expected).norm() / expected.norm(), kRelativeTolerance) << "first " << first;
  // Other column counts: the double factor.
  Eigen::MatrixXd B1 = B.leftCols(1), X1;
  flt.Solve(B1, &X1);
  EXPECT_LT((X1 - expected.leftCols(1)).norm() / expected.col(0).norm(), kRelativeTolerance);
  // Simplicial: no float copy.
  options.kind = SparseCholesky::Kind::kSimplicial;
  SparseCholesky simplicial;
  ASSERT_TRUE(simplicial.Factorize(M, options, &error)) << error;
  EXPECT_FALSE(simplicial.single_precision());
  std::printf("[ info ] float factor: relative error %.2e before refinement (double %.2e)\n", first,
              double_error);
}

TEST(SparseCholesky, ReportsNotPositiveDefinite) {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
  testing::MakeIcosphere(1.0, 2, &V, &F);
  const Eigen::SparseMatrix<double> L = CotangentLaplacian(V, F);  // singular (constants)
  SparseCholesky chol;
  std::string error;
  SparseCholesky::Options options;
  Eigen::SparseMatrix<double> negative = -L;
  EXPECT_FALSE(chol.Factorize(negative, options, &error));
  EXPECT_NE(error.find("not positive definite"), std::string::npos) << error;
  EXPECT_FALSE(chol.Factorize(L, options, &error)) << "singular matrix accepted";
  options.kind = SparseCholesky::Kind::kSupernodal;
  EXPECT_FALSE(chol.Factorize(negative, options, &error));
  EXPECT_FALSE(chol.factored());
  Eigen::MatrixXd X;
  EXPECT_THROW(chol.Solve(Eigen::MatrixXd::Zero(3, 3), &X), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
