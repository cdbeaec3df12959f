#include "calibration/rig_comparison.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mvcap {

bool RigComparison::Within(double focal_percent, double principal_point_px, double centre_mm,
                           double rotation_deg) const {
  return max_focal_error_percent <= focal_percent &&
         max_principal_point_error_px <= principal_point_px && max_centre_error_mm <= centre_mm &&
         max_rotation_error_deg <= rotation_deg;
}

std::string RigComparison::BriefReport() const {
  char buf[256];
  std::snprintf(
      buf, sizeof(buf),
      "max focal error %.3f%%, principal point %.2f px, centre %.2f mm, rotation %.3f deg "
      "(scale to truth %.5f)",
      max_focal_error_percent, max_principal_point_error_px, max_centre_error_mm,
      max_rotation_error_deg, scale_to_truth);
  return buf;
}

RigComparison CompareRigs(const Rig& truth, const Rig& est) {
  const int n = static_cast<int>(truth.cameras.size());
  if (n < 3) throw std::invalid_argument("CompareRigs: need at least 3 cameras");
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (int i = 0; i < n; ++i) {
    const int k = est.Find(truth.cameras[i].name);
    if (k < 0)
      throw std::invalid_argument("CompareRigs: the estimate lacks camera '" +
                                  truth.cameras[i].name + "'");
    src.col(i) = est.cameras[k].CenterInWorld();
    dst.col(i) = truth.cameras[i].CenterInWorld();
  }
  const Eigen::Matrix4d sim = Eigen::umeyama(src, dst, true);
  RigComparison out;
  out.scale_to_truth = sim.topLeftCorner<3, 3>().col(0).norm();
  const Eigen::Matrix3d R_truth_from_est = sim.topLeftCorner<3, 3>() / out.scale_to_truth;
  for (int i = 0; i < n; ++i) {
    const Camera& t = truth.cameras[i];
    const Camera& e = est.cameras[est.Find(t.name)];
    CameraComparison c;
    c.name = t.name;
    const Eigen::Vector3d centre = (sim * e.CenterInWorld().homogeneous()).head<3>();
    const Eigen::Matrix3d R_est =
        e.cam_from_world.rotation.toRotationMatrix() * R_truth_from_est.transpose();
    c.rotation_error_deg =
        Eigen::AngleAxisd(R_est * t.cam_from_world.rotation.toRotationMatrix().transpose())
            .angle() *
        180.0 / M_PI;
    c.focal_error_percent = 100.0 * std::abs(e.fx() / t.fx() - 1.0);
    c.principal_point_error_px = std::hypot(e.cx() - t.cx(), e.cy() - t.cy());
    c.centre_error_mm = 1000.0 * (centre - t.CenterInWorld()).norm();
    out.max_focal_error_percent = std::max(out.max_focal_error_percent, c.focal_error_percent);
    out.max_principal_point_error_px =
        std::max(out.max_principal_point_error_px, c.principal_point_error_px);
    out.max_centre_error_mm = std::max(out.max_centre_error_mm, c.centre_error_mm);
    out.max_rotation_error_deg = std::max(out.max_rotation_error_deg, c.rotation_error_deg);
    out.cameras.push_back(c);
  }
  return out;
}

}  // namespace mvcap
