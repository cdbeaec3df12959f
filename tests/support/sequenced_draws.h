#pragma once
/// Random vectors and rotations drawn one coefficient after another. C++ leaves the order in which
/// a call's arguments are evaluated open (gcc goes right to left, clang left to right), so
/// `Eigen::Vector3d(u(rng), u(rng), u(rng))` builds a different vector under each compiler; these
/// draw x (or w) first, then the next, whatever the compiler.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mvcap {

/// An N-vector whose coefficients are `draw()`, `draw()`, ... in index order.
template <int N, class Draw>
Eigen::Matrix<double, N, 1> DrawVector(Draw&& draw) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = draw();
  return v;
}

/// A unit quaternion from four draws in the order w, x, y, z (as Eigen::Quaterniond(w, x, y, z)
/// reads them), normalized. The draws must not all be 0.
template <class Draw>
Eigen::Quaterniond DrawUnitQuaternion(Draw&& draw) {
  const Eigen::Vector4d wxyz = DrawVector<4>(draw);
  return Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized();
}

}  // namespace mvcap
