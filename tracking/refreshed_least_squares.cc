#include "tracking/refreshed_least_squares.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace mvcap {
namespace {

// The residuals and Jacobian rows of the whole problem at the current parameters, refreshed by
// Ceres before each evaluation.
// Ceres varies only the active parameters (`active_values`, A); the full vector `x` (N) is
// filled from them before each evaluation.
class ResidualCache : public ceres::EvaluationCallback {
 public:
  ResidualCache(const RefreshedProblem& problem, const double* active_values, Eigen::VectorXd* x)
      : problem_(problem), active_values_(active_values), x_(x) {}

  void PrepareForEvaluation(bool evaluate_jacobians, bool new_evaluation_point) override {
    if (!evaluate_jacobians && !new_evaluation_point && evaluated_) return;
    for (size_t a = 0; a < problem_.active.size(); ++a)
      (*x_)[problem_.active[a]] = active_values_[a];
    problem_.evaluate(x_->data(), evaluate_jacobians, &values_,
                      evaluate_jacobians ? &jacobian_ : nullptr);
    evaluated_ = true;
    have_jacobian_ = evaluate_jacobians;
  }

  const Eigen::VectorXd& values() const { return values_; }
  const RowMajorMatrix& jacobian() const { return jacobian_; }
  bool have_jacobian() const { return have_jacobian_; }

 private:
  const RefreshedProblem& problem_;
  const double* active_values_;
  Eigen::VectorXd* x_;
  Eigen::VectorXd values_;
  RowMajorMatrix jacobian_;
  bool evaluated_ = false, have_jacobian_ = false;
};

// One block's rows of the cache, over the active parameters.
class CachedBlock : public ceres::CostFunction {
 public:
  CachedBlock(const ResidualCache& cache, int num_active, int offset, int size)
      : cache_(cache), offset_(offset) {
    set_num_residuals(size);
    mutable_parameter_block_sizes()->push_back(num_active);
  }

  bool Evaluate(double const* const* /*parameters*/, double* residuals,
                double** jacobians) const override {
    const int rows = num_residuals();
    for (int r = 0; r < rows; ++r) residuals[r] = cache_.values()[offset_ + r];
    if (jacobians == nullptr || jacobians[0] == nullptr) return true;
    if (!cache_.have_jacobian()) return false;
    const int cols = static_cast<int>(cache_.jacobian().cols());
    std::copy_n(cache_.jacobian().data() + static_cast<Eigen::Index>(offset_) * cols, rows * cols,
                jacobians[0]);
    return true;
  }

 private:
  const ResidualCache& cache_;
  int offset_;
};

void CheckProblem(const RefreshedProblem& problem, const Eigen::VectorXd& x) {
  const int n = problem.num_params;
  if (n < 1 || x.size() != n || problem.lower.size() != n || problem.upper.size() != n)
    throw std::invalid_argument("SolveRefreshedProblem: parameter and bound sizes must agree");
  for (int a : problem.active)
    if (a < 0 || a >= n)
      throw std::invalid_argument("SolveRefreshedProblem: active index out of range");
  for (const RefreshedBlock& b : problem.blocks)
    if (b.size < 1 || !(b.huber_scale >= 0) || !(b.weight >= 0))
      throw std::invalid_argument("SolveRefreshedProblem: block size >= 1, scale and weight >= 0");
  if (!problem.evaluate) throw std::invalid_argument("SolveRefreshedProblem: no evaluate function");
}

ceres::LossFunction* BlockLoss(const RefreshedBlock& block) {
  ceres::LossFunction* huber =
      block.huber_scale > 0 ? new ceres::HuberLoss(block.huber_scale) : nullptr;
  if (block.weight == 1.0) return huber;
  return new ceres::ScaledLoss(huber, block.weight, ceres::TAKE_OWNERSHIP);
}

void AddBounds(const RefreshedProblem& problem, double* active_values,
               ceres::Problem* ceres_problem) {
  for (size_t a = 0; a < problem.active.size(); ++a) {
    const int i = problem.active[a];
    if (std::isfinite(problem.lower[i]))
      ceres_problem->SetParameterLowerBound(active_values, static_cast<int>(a), problem.lower[i]);
    if (std::isfinite(problem.upper[i]))
      ceres_problem->SetParameterUpperBound(active_values, static_cast<int>(a), problem.upper[i]);
  }
}

RefreshedTermination FromCeres(ceres::TerminationType type) {
  switch (type) {
    case ceres::CONVERGENCE:
      return RefreshedTermination::kConverged;
    case ceres::NO_CONVERGENCE:
      return RefreshedTermination::kMaxIterations;
    default:
      return RefreshedTermination::kFailure;
  }
}

const char* TerminationName(RefreshedTermination t) {
  switch (t) {
    case RefreshedTermination::kNotRun:
      return "not run";
    case RefreshedTermination::kConverged:
      return "converged";
    case RefreshedTermination::kMaxIterations:
      return "iteration limit";
    case RefreshedTermination::kFailure:
      return "failure";
  }
  return "?";
}

}  // namespace

void RefreshedSolveOptions::Check() const {
  if (max_iterations < 1 || !(initial_trust_region_radius > 0))
    throw std::invalid_argument(
        "RefreshedSolveOptions: max_iterations >= 1 and initial_trust_region_radius > 0");
}

std::string RefreshedSolveSummary::BriefReport() const {
  std::ostringstream os;
  os << "Ceres fit: " << TerminationName(termination) << ", " << iterations << " steps ("
     << successful_steps << " kept), cost " << initial_cost << " -> " << final_cost;
  return os.str();
}

RefreshedSolveSummary SolveRefreshedProblem(const RefreshedProblem& problem,
                                            const RefreshedSolveOptions& options,
                                            Eigen::VectorXd* x) {
  options.Check();
  CheckProblem(problem, *x);
  RefreshedSolveSummary summary;
  if (problem.active.empty() || problem.blocks.empty()) return summary;

  const int num_active = static_cast<int>(problem.active.size());
  std::vector<double> active_values(num_active);
  for (int a = 0; a < num_active; ++a) active_values[a] = (*x)[problem.active[a]];
  ResidualCache cache(problem, active_values.data(), x);
  ceres::Problem::Options problem_options;
  problem_options.evaluation_callback = &cache;
  ceres::Problem ceres_problem(problem_options);
  int offset = 0;
  for (const RefreshedBlock& block : problem.blocks) {
    ceres_problem.AddResidualBlock(new CachedBlock(cache, num_active, offset, block.size),
                                   BlockLoss(block), active_values.data());
    offset += block.size;
  }
  AddBounds(problem, active_values.data(), &ceres_problem);

  ceres::Solver::Options solver_options;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.initial_trust_region_radius = options.initial_trust_region_radius;
  solver_options.logging_type = ceres::SILENT;
  solver_options.num_threads = 1;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &ceres_problem, &ceres_summary);
  for (int a = 0; a < num_active; ++a) (*x)[problem.active[a]] = active_values[a];

  summary.termination = FromCeres(ceres_summary.termination_type);
  summary.successful_steps = ceres_summary.num_successful_steps;
  summary.iterations = ceres_summary.num_successful_steps + ceres_summary.num_unsuccessful_steps;
  summary.initial_cost = 2 * ceres_summary.initial_cost;
  summary.final_cost = 2 * ceres_summary.final_cost;
  summary.ceres_report = ceres_summary.BriefReport();
  return summary;
}

}  // namespace mvcap
