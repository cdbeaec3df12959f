#include "calibration/intrinsics_prior.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <stdexcept>

#include "calibration/rig_calibrator.h"

namespace mvcap {
namespace {

// r = W (x - mean) over x = [intr (4), dist (num_dist)]: linear, so the Jacobian is W itself.
class IntrinsicsPriorCost : public ceres::CostFunction {
 public:
  IntrinsicsPriorCost(const Eigen::VectorXd& mean, const Eigen::MatrixXd& w, int num_dist)
      : mean_(mean), w_(w), num_dist_(num_dist) {
    set_num_residuals(static_cast<int>(w.rows()));
    mutable_parameter_block_sizes()->push_back(4);
    mutable_parameter_block_sizes()->push_back(std::max(num_dist, 1));
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::VectorXd x(mean_.size());
    for (int k = 0; k < 4; ++k) x[k] = parameters[0][k];
    for (int k = 0; k < num_dist_; ++k) x[4 + k] = parameters[1][k];
    Eigen::Map<Eigen::VectorXd>(residuals, w_.rows()) = w_ * (x - mean_);
    if (!jacobians) return true;
    const int dist_block = std::max(num_dist_, 1);
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
          jacobians[0], w_.rows(), 4);
      j = w_.leftCols(4);
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
          jacobians[1], w_.rows(), dist_block);
      j.setZero();
      j.leftCols(num_dist_) = w_.rightCols(num_dist_);
    }
    return true;
  }

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd w_;
  int num_dist_;
};

}  // namespace

ceres::CostFunction* MakeIntrinsicsPriorCost(const IntrinsicsPrior& prior, int num_dist) {
  const int n = 4 + num_dist;
  if (prior.covariance.rows() != n || prior.covariance.cols() != n ||
      static_cast<int>(prior.camera.dist.size()) != num_dist)
    throw std::invalid_argument(
        "MakeIntrinsicsPriorCost: covariance must be (4 + num_dist) square");
  Eigen::VectorXd mean(n);
  mean << prior.camera.fx(), prior.camera.fy(), prior.camera.cx(), prior.camera.cy(),
      Eigen::Map<const Eigen::VectorXd>(prior.camera.dist.data(), num_dist);
  // W = D^-1/2 V^T over the well-determined directions.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(
      0.5 * (prior.covariance + prior.covariance.transpose()));
  const double top = es.eigenvalues().maxCoeff();
  if (!(top > 0)) throw std::invalid_argument("MakeIntrinsicsPriorCost: zero covariance");
  std::vector<int> keep;
  for (int k = 0; k < n; ++k)
    if (es.eigenvalues()[k] > 1e-12 * top) keep.push_back(k);
  Eigen::MatrixXd w(keep.size(), n);
  for (size_t r = 0; r < keep.size(); ++r)
    w.row(r) = prior.sigma_px * es.eigenvectors().col(keep[r]).transpose() /
               std::sqrt(es.eigenvalues()[keep[r]]);
  return new IntrinsicsPriorCost(mean, w, num_dist);
}

bool CalibrateIntrinsicsTake(const Board& board, const TakeDetections& detections,
                             const RigCalibrationOptions& options, int min_frames,
                             const std::string& source, std::vector<IntrinsicsPrior>* priors,
                             std::vector<IntrinsicsTakeSummary>* summaries,
                             std::vector<std::string>* skipped, std::string* error) {
  RigCalibrationOptions one = options;
  one.floor_frame = -1;
  one.estimate_time_offsets = false;
  one.refine_intrinsics = true;
  one.fixed_intrinsics.clear();
  one.initial_intrinsics = Rig();
  one.intrinsics_priors.clear();
  one.uncertainty.enabled = true;
  const int nd = options.intrinsics.num_dist;
  for (size_t c = 0; c < detections.camera_names.size(); ++c) {
    const std::string& name = detections.camera_names[c];
    if (detections.NumAccepted(static_cast<int>(c)) < min_frames) {
      skipped->push_back(name);
      continue;
    }
    TakeDetections single;
    single.num_frames = detections.num_frames;
    single.camera_names = {name};
    single.image_widths = {detections.image_widths[c]};
    single.image_heights = {detections.image_heights[c]};
    single.per_camera = {detections.per_camera[c]};
    if (c < detections.timestamps_ns.size()) single.timestamps_ns = {detections.timestamps_ns[c]};
    Rig rig;
    RigCalibrationSummary s;
    std::string why;
    if (!CalibrateRig(board, single, one, &rig, &s, &why)) {
      *error = source + ": camera " + name + ": " + why;
      return false;
    }
    if (!s.uncertainty.computed) {
      *error = source + ": camera " + name + ": no covariance (" + s.uncertainty.message + ")";
      return false;
    }
    IntrinsicsPrior p;
    p.camera = rig.cameras[0];
    p.camera.cam_from_world = Rigid3d();
    p.covariance = s.uncertainty.cameras[0].covariance.topLeftCorner(4 + nd, 4 + nd);
    p.sigma_px = s.uncertainty.sigma_px;
    p.source = source;
    priors->push_back(p);
    IntrinsicsTakeSummary ts;
    ts.camera = name;
    ts.rms_px = s.rms_px;
    ts.frames_used = s.cameras[0].frames_used;
    ts.coverage = s.cameras[0].coverage;
    ts.uncertainty = s.uncertainty.cameras[0];
    summaries->push_back(ts);
  }
  return true;
}

}  // namespace mvcap
