#pragma once
/// Rigid transforms named target_from_source (docs/conventions.md).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <iosfwd>

namespace mvcap {

/// Transforms a point x from frame a to frame b as: x_in_b = rotation * x_in_a + translation.
/// Name instances `b_from_a` (`cam_from_world`).
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}
  /// From a rotation matrix (must be orthonormal, det +1) and a translation.
  Rigid3d(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : rotation(R), translation(t) {}

  /// 3x4 matrix [R | t].
  Eigen::Matrix<double, 3, 4> ToMatrix() const;
  /// a_from_b for this b_from_a.
  Rigid3d Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& x_in_a) const {
    return rotation * x_in_a + translation;
  }
};

/// c_from_a = c_from_b * b_from_a.
Rigid3d operator*(const Rigid3d& c_from_b, const Rigid3d& b_from_a);
std::ostream& operator<<(std::ostream& os, const Rigid3d& t);

/// Angle of the rotation between two transforms, degrees.
double RotationDifferenceDeg(const Rigid3d& a, const Rigid3d& b);

}  // namespace mvcap
