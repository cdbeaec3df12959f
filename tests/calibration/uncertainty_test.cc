// ComputeCameraCovariances on a problem small enough to solve by hand: the mean of G clusters of
// n values, each cluster with its own nuisance slope (eliminated as a local group).

#include "calibration/uncertainty.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

namespace mvcap {
namespace {

// y = mu + u_c * x with x = +-1 alternating: intr[0] is mu, u_c the cluster's local block.
struct ClusterValue {
  double y, x;
  template <typename T>
  bool operator()(const T* intr, const T* u, T* r) const {
    r[0] = T(y) - intr[0] - u[0] * T(x);
    return true;
  }
};

struct MeanProblem {
  double intr[4] = {0, 0, 0, 0};
  std::vector<double> slopes;
  ceres::Problem problem;
  CovarianceBlocks blocks;
};

// G clusters of n values: a per-cluster offset (std 1, shared by the cluster's values) plus
// independent noise (std 0.1), solved for mu and the slopes.
void Build(int clusters, int n, std::mt19937* rng, MeanProblem* p) {
  std::normal_distribution<double> offset(0, 1), noise(0, 0.1);
  p->slopes.assign(clusters, 0.0);
  for (int c = 0; c < clusters; ++c) {
    const double b = offset(*rng);
    for (int i = 0; i < n; ++i) {
      const double x = i % 2 ? 1.0 : -1.0;
      p->problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ClusterValue, 1, 4, 1>(
                                      new ClusterValue{b + noise(*rng), x}),
                                  nullptr, p->intr, &p->slopes[c]);
    }
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &p->problem, &summary);
  CameraParameterBlocks cam;
  cam.intr = p->intr;
  cam.num_dist = 0;
  p->blocks.cameras.push_back(cam);
  for (double& s : p->slopes) p->blocks.local.push_back({&s});
}

// With equal clusters the mean's leverage in each cluster is 1/G, so the leave-one-cluster-out
// correction scales each cluster's contribution to the mean by G / (G - 1): the variance grows by
// (G / (G - 1))^2 exactly (by G / (G - 1) with the unbiased one), and the plain sandwich equals
// sum_c (n (ybar_c - ybar))^2 / (G n)^2.
TEST(CameraCovariances, LeaveOneFrameOutScalesTheSandwichByTheClustersLeverage) {
  std::mt19937 rng(3);
  const int kClusters = 6, kValues = 10;
  MeanProblem p;
  Build(kClusters, kValues, &rng, &p);
  std::vector<Eigen::MatrixXd> cov, global, plain, unbiased, corrected;
  std::string error;
  ASSERT_TRUE(ComputeCameraCovariances(&p.problem, p.blocks, 1, &cov, &global, &plain,
                                       ClusterCorrection::kNone, &error))
      << error;
  ASSERT_TRUE(ComputeCameraCovariances(&p.problem, p.blocks, 1, &cov, &global, &unbiased,
                                       ClusterCorrection::kUnbiased, &error))
      << error;
  ASSERT_TRUE(ComputeCameraCovariances(&p.problem, p.blocks, 1, &cov, &global, &corrected,
                                       ClusterCorrection::kLeaveOneOut, &error))
      << error;
  // (J^T J)^-1 of a mean over G n values.
  EXPECT_NEAR(cov[0](0, 0), 1.0 / (kClusters * kValues), 1e-12);
  const double g = kClusters;
  // Relative tolerance: the solve's convergence (its residuals are exact to ~1e-10).
  constexpr double kRel = 1e-6;
  EXPECT_NEAR(corrected[0](0, 0) / plain[0](0, 0), (g / (g - 1)) * (g / (g - 1)), kRel);
  // The unbiased one scales each contribution by (G / (G - 1))^1/2.
  EXPECT_NEAR(unbiased[0](0, 0) / plain[0](0, 0), g / (g - 1), kRel);
  // The per-cluster offsets (std 1) dominate the noise (std 0.1 over 10 values): the sandwich
  // sees them where sigma^2 (J^T J)^-1 cannot; its expectation is (G - 1) / G^2 per unit offset
  // variance, so it lies far above the iid variance 0.1^2 / (G n).
  EXPECT_GT(plain[0](0, 0), 10 * 0.01 / (kClusters * kValues));
}

}  // namespace
}  // namespace mvcap
