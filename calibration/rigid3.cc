#include "calibration/rigid3.h"

#include <cmath>
#include <ostream>

namespace mvcap {

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond r_inv = rotation.conjugate();
  return Rigid3d(r_inv, -(r_inv * translation));
}

Rigid3d operator*(const Rigid3d& c_from_b, const Rigid3d& b_from_a) {
  return Rigid3d((c_from_b.rotation * b_from_a.rotation).normalized(),
                 c_from_b.rotation * b_from_a.translation + c_from_b.translation);
}

std::ostream& operator<<(std::ostream& os, const Rigid3d& t) {
  const Eigen::Quaterniond& q = t.rotation;
  os << "Rigid3d(q_wxyz=[" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z() << "], t=["
     << t.translation.x() << ", " << t.translation.y() << ", " << t.translation.z() << "])";
  return os;
}

double RotationDifferenceDeg(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.angularDistance(b.rotation) * 180.0 / M_PI;
}

}  // namespace mvcap
