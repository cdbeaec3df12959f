#include "tracking/refreshed_least_squares.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

namespace mvcap {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A 2-D rigid alignment with nearest-neighbour matches (ICP): the model is an ellipse sampled at
// 200 points, the scene the same points moved by the true transform, with Gaussian noise and a
// share of far outliers. Parameters: tx, ty, angle, and a fourth one left out of `active`.
struct IcpScene {
  static constexpr int kPoints = 200;
  static constexpr double kNoise = 0.01;  // metres, per coordinate
  const double outliers;  // share of scene points moved 3-4 m away (the far side, +x)
  Eigen::Matrix2Xd model, scene;
  Eigen::Vector3d truth{0.3, -0.2, 0.25};
  std::vector<int> match;
  int refreshes = 0;

  explicit IcpScene(double outlier_share = 0) : outliers(outlier_share) {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0, kNoise);
    std::uniform_real_distribution<double> unit(0, 1);
    model.resize(2, kPoints);
    scene.resize(2, kPoints);
    const Eigen::Rotation2Dd rot(truth[2]);
    for (int i = 0; i < kPoints; ++i) {
      const double a = 2 * M_PI * i / kPoints;
      model.col(i) = Eigen::Vector2d(1.0 * std::cos(a), 0.5 * std::sin(a));
      // One draw per statement: a call's arguments are evaluated in an unspecified order
      // (gcc right to left, clang left to right), which gave each compiler another scene.
      const double noise_x = noise(rng), noise_y = noise(rng);
      scene.col(i) = rot * model.col(i) + truth.head<2>() + Eigen::Vector2d(noise_x, noise_y);
      if (unit(rng) < outliers) {
        const double away_x = 3 + unit(rng), away_y = 3 * unit(rng);
        scene.col(i) += Eigen::Vector2d(away_x, away_y);
      }
    }
    match.assign(kPoints, 0);
  }

  Eigen::Vector2d Moved(const double* x, int i) const {
    return Eigen::Rotation2Dd(x[2]) * model.col(i) + Eigen::Vector2d(x[0], x[1]);
  }

  RefreshedProblem Problem(double huber_scale = 0.05) {
    RefreshedProblem p;
    p.num_params = 4;
    p.active = {0, 1, 2};
    p.lower = Eigen::Vector4d::Constant(-kInf);
    p.upper = Eigen::Vector4d::Constant(kInf);
    p.blocks.assign(kPoints, RefreshedBlock{2, huber_scale, 1.0});
    p.evaluate = [this](const double* x, bool refresh, Eigen::VectorXd* values, RowMajorMatrix* J) {
      if (refresh) Refresh(x);
      values->resize(2 * kPoints);
      if (J) J->setZero(2 * kPoints, 3);
      for (int i = 0; i < kPoints; ++i) {
        const int m = match[i];
        values->segment<2>(2 * i) = Moved(x, m) - scene.col(i);
        if (!J) continue;
        const Eigen::Vector2d q = model.col(m);
        const double c = std::cos(x[2]), s = std::sin(x[2]);
        J->block<2, 3>(2 * i, 0) << 1, 0, -s * q.x() - c * q.y(), 0, 1, c * q.x() - s * q.y();
      }
    };
    return p;
  }

  void Refresh(const double* x) {
    ++refreshes;
    for (int i = 0; i < kPoints; ++i) {
      double best = kInf;
      for (int m = 0; m < kPoints; ++m) {
        const double d = (Moved(x, m) - scene.col(i)).squaredNorm();
        if (d < best) best = d, match[i] = m;
      }
    }
  }
};

TEST(RefreshedLeastSquares, AlignsWithMatchesRefoundAtEachIterate) {
  IcpScene scene;
  RefreshedSolveOptions options;
  // With matches re-found at each iterate the fit converges linearly, like ICP: on this scene
  // Ceres keeps every step and converges after 32 (gcc and clang alike, now that the scene's
  // draws are sequenced); 50 leaves room for another scene's slower tail.
  options.max_iterations = 50;
  Eigen::VectorXd x = Eigen::Vector4d(0, 0, 0, 0.7);
  const RefreshedSolveSummary s = SolveRefreshedProblem(scene.Problem(), options, &x);
  EXPECT_EQ(s.termination, RefreshedTermination::kConverged) << s.BriefReport();
  // Nearest-neighbour matches from the start pose are far off (the start is 0.36 m and 14
  // degrees away): only re-found matches reach the truth.
  EXPECT_GT(scene.refreshes, 2) << s.BriefReport();
  EXPECT_LT(s.final_cost, s.initial_cost);
  // The matches snap to model samples 3.1 cm apart along the ellipse, so each residual carries a
  // sampling error of up to half a spacing along the curve on top of the noise; averaged over
  // the ~180 inliers, 5 mm and 5 mrad bound the estimate's error with a wide margin.
  constexpr double kTolerance = 0.005;
  EXPECT_NEAR(x[0], scene.truth[0], kTolerance);
  EXPECT_NEAR(x[1], scene.truth[1], kTolerance);
  EXPECT_NEAR(x[2], scene.truth[2], kTolerance);
  EXPECT_EQ(x[3], 0.7) << "an inactive parameter moved";
}

TEST(RefreshedLeastSquares, HuberLossBoundsThePullOfOutliers) {
  // 10% of the scene 3-4 m off to one side. Each outlier pulls with a constant force (the Huber
  // scale) instead of its distance: about 20 * 0.05 against 180 inliers' stiffness, a bias of a
  // centimetre or two; the squared loss is dragged by about 0.1 * 3.5 m.
  constexpr double kOutlierShare = 0.1;
  RefreshedSolveOptions options;
  options.max_iterations = 30;
  IcpScene robust_scene(kOutlierShare), squared_scene(kOutlierShare);
  Eigen::VectorXd robust = Eigen::Vector4d::Zero(), squared = Eigen::Vector4d::Zero();
  SolveRefreshedProblem(robust_scene.Problem(0.05), options, &robust);
  SolveRefreshedProblem(squared_scene.Problem(0.0), options, &squared);
  const double robust_error = (robust.head<2>() - robust_scene.truth.head<2>()).norm();
  const double squared_error = (squared.head<2>() - squared_scene.truth.head<2>()).norm();
  EXPECT_LT(robust_error, 0.03);
  EXPECT_GT(squared_error, 0.1);
}

TEST(RefreshedLeastSquares, KeepsParametersWithinTheirBounds) {
  IcpScene scene;
  RefreshedProblem problem = scene.Problem();
  problem.upper[0] = 0.2;  // below the true 0.3
  RefreshedSolveOptions options;
  options.max_iterations = 30;
  Eigen::VectorXd x = Eigen::Vector4d::Zero();
  SolveRefreshedProblem(problem, options, &x);
  EXPECT_LE(x[0], 0.2);
  EXPECT_NEAR(x[0], 0.2, 1e-6) << "the best feasible tx lies on the bound";
}

TEST(RefreshedLeastSquares, RejectsMalformedProblems) {
  IcpScene scene;
  RefreshedProblem problem = scene.Problem();
  Eigen::VectorXd x = Eigen::Vector3d::Zero();  // 3, not 4
  EXPECT_THROW(SolveRefreshedProblem(problem, RefreshedSolveOptions(), &x), std::invalid_argument);
  x = Eigen::Vector4d::Zero();
  problem.active = {5};
  EXPECT_THROW(SolveRefreshedProblem(problem, RefreshedSolveOptions(), &x), std::invalid_argument);
  RefreshedSolveOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(SolveRefreshedProblem(scene.Problem(), bad, &x), std::invalid_argument);
}

TEST(RefreshedLeastSquares, DoesNothingWithoutActiveParameters) {
  IcpScene scene;
  RefreshedProblem problem = scene.Problem();
  problem.active.clear();
  Eigen::VectorXd x = Eigen::Vector4d(0.1, 0.2, 0.3, 0.4);
  const RefreshedSolveSummary s = SolveRefreshedProblem(problem, RefreshedSolveOptions(), &x);
  EXPECT_EQ(s.termination, RefreshedTermination::kNotRun);
  EXPECT_EQ(x, Eigen::Vector4d(0.1, 0.2, 0.3, 0.4));
  EXPECT_EQ(scene.refreshes, 0);
}

}  // namespace
}  // namespace mvcap
