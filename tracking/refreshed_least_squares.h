#pragma once
/// Robust least squares on Ceres for problems whose correspondences change with the parameters.
///
/// The silhouette fit of the pose tracker matches image contour samples to the template's
/// projected outline, and those matches must be found again at every iterate. Ceres allows it
/// through an EvaluationCallback: before each evaluation the caller's `evaluate` computes all
/// residuals (and their Jacobian rows) at once, re-finding the correspondences whenever Ceres
/// asks for Jacobians (at the start and after every accepted step; a candidate step is judged
/// with the matches of the point it starts from). Each residual block is a thin cost function
/// that reads its rows from that cache, so the Ceres problem keeps a fixed layout: a
/// correspondence that is not found has a residual of zero and a zero Jacobian row.

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace mvcap {

/// One residual block: `size` rows; its cost is `weight` * Huber(|r|, huber_scale) (squared
/// norm when huber_scale is 0), Huber(s, d) = s^2 for s <= d, 2 d s - d^2 beyond.
struct RefreshedBlock {
  int size = 1;
  double huber_scale = 0;
  double weight = 1;
};

/// Row-major Jacobian: rows of all blocks x active parameters.
using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct RefreshedProblem {
  int num_params = 0;            ///< N: length of the parameter vector
  std::vector<int> active;       ///< the indices of the parameters varied (A, each in [0, N))
  Eigen::VectorXd lower, upper;  ///< N bounds each (+-infinity where there is none)
  std::vector<RefreshedBlock> blocks;
  /// Fills `values` (the sum of the block sizes, in block order) at `x` (N) and, when
  /// `jacobian` is not null, the Jacobian rows over the active parameters (rows x A).
  /// `refresh`: find the correspondences again at x first.
  std::function<void(const double* x, bool refresh, Eigen::VectorXd* values,
                     RowMajorMatrix* jacobian)>
      evaluate;
};

struct RefreshedSolveOptions {
  int max_iterations = 5;                    ///< Ceres iterations (steps tried, kept or not)
  double initial_trust_region_radius = 1e3;  ///< 1 / the initial Levenberg-Marquardt damping

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

enum class RefreshedTermination {
  kNotRun,         ///< no active parameter
  kConverged,      ///< Ceres' function, gradient or parameter tolerance was reached
  kMaxIterations,  ///< the iteration limit was reached first
  kFailure,        ///< Ceres failed (e.g. a non-finite cost)
};

struct RefreshedSolveSummary {
  RefreshedTermination termination = RefreshedTermination::kNotRun;
  int iterations = 0;  ///< steps tried (successful and unsuccessful)
  int successful_steps = 0;
  /// Costs as sum of weight * Huber over the blocks (twice Ceres' own 1/2-scaled cost).
  double initial_cost = 0, final_cost = 0;
  std::string ceres_report;  ///< Ceres' BriefReport()

  std::string BriefReport() const;
};

/// Minimizes the problem over its active parameters from `x` (N; updated in place, kept within
/// the bounds) by Ceres' Levenberg-Marquardt with the dense normal-equations (Cholesky) solver.
/// Throws std::invalid_argument on a malformed problem (sizes, indices, a missing evaluate
/// function).
RefreshedSolveSummary SolveRefreshedProblem(const RefreshedProblem& problem,
                                            const RefreshedSolveOptions& options,
                                            Eigen::VectorXd* x);

}  // namespace mvcap
