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
