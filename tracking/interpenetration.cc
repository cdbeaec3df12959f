#include "tracking/interpenetration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "deform/skeleton.h"

namespace mvcap {
namespace {

int Joint(const Skeleton& skeleton, StandardJoint j) {
  const int index = skeleton.Find(StandardJointName(static_cast<int>(j)));
  if (index < 0)
    throw std::invalid_argument("InterpenetrationModel: the template has no joint " +
                                StandardJointName(static_cast<int>(j)));
  return index;
}

/// Closest point of segment a-b to q: the parameter s in [0, 1].
double ClosestOnSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Vector3d& q) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 < 1e-18) return 0;
  return std::clamp((q - a).dot(ab) / len2, 0.0, 1.0);
}

/// Distance of q to the polyline through `points`; `segment` and `s` locate the closest point.
double DistanceToPolyline(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& q,
                          int* segment, double* s) {
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k + 1 < points.size(); ++k) {
    const double t = ClosestOnSegment(points[k], points[k + 1], q);
    const double d = (q - (points[k] + t * (points[k + 1] - points[k]))).norm();
    if (d < best) best = d, *segment = static_cast<int>(k), *s = t;
  }
  return best;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

/// Offset of q from its closest point on the polyline, split into the components along the
/// unit `left` and `front` directions (both orthogonal to the axis segment's direction at it).
struct AxisOffset {
  double left = 0, front = 0;
  int segment = 0;
  double s = 0;
  Eigen::Vector3d left_dir, front_dir;
};

AxisOffset OffsetFromAxis(const std::vector<Eigen::Vector3d>& axis, const Eigen::Vector3d& left,
                          const Eigen::Vector3d& q) {
  AxisOffset o;
  DistanceToPolyline(axis, q, &o.segment, &o.s);
  const Eigen::Vector3d up = (axis[o.segment + 1] - axis[o.segment]).normalized();
  o.left_dir = (left - left.dot(up) * up).normalized();
  o.front_dir = up.cross(o.left_dir);
  const Eigen::Vector3d c = axis[o.segment] + o.s * (axis[o.segment + 1] - axis[o.segment]);
  o.left = (q - c).dot(o.left_dir);
  o.front = (q - c).dot(o.front_dir);
  return o;
}

}  // namespace

InterpenetrationModel InterpenetrationModel::FromTemplate(const SkinnedMesh& body,
                                                          double percentile) {
  if (!(percentile >= 0 && percentile <= 1))
    throw std::invalid_argument("InterpenetrationModel: percentile must be in [0, 1]");
  const Skeleton& sk = body.skeleton;
  InterpenetrationModel model;
  using SJ = StandardJoint;
  model.torso_axis = {Joint(sk, SJ::kPelvis), Joint(sk, SJ::kSpine), Joint(sk, SJ::kChest),
                      Joint(sk, SJ::kNeck)};
  model.left_shoulder = Joint(sk, SJ::kLeftShoulder);
  model.right_shoulder = Joint(sk, SJ::kRightShoulder);
  const Eigen::MatrixX3d rest = sk.RestPositions();
  std::vector<Eigen::Vector3d> axis;
  for (int j : model.torso_axis) axis.push_back(rest.row(j).transpose());
  const Eigen::Vector3d left =
      (rest.row(model.left_shoulder) - rest.row(model.right_shoulder)).transpose();

  const int spine = Joint(sk, SJ::kSpine), chest = Joint(sk, SJ::kChest);
  const int elbows[2] = {Joint(sk, SJ::kLeftElbow), Joint(sk, SJ::kRightElbow)};
  const int wrists[2] = {Joint(sk, SJ::kLeftWrist), Joint(sk, SJ::kRightWrist)};
  const int shoulders[2] = {model.left_shoulder, model.right_shoulder};
  const double cone = std::tan(25.0 * M_PI / 180);
  std::vector<double> widths, depths, arm_d;
  for (int i = 0; i < body.num_vertices(); ++i) {
    const Eigen::Vector3d x = body.mesh.V.row(i).transpose();
    const int label = body.labels[i];
    if (label == spine || label == chest) {
      const AxisOffset o = OffsetFromAxis(axis, left, x);
      if (std::abs(o.front) < cone * std::abs(o.left)) widths.push_back(std::abs(o.left));
      if (std::abs(o.left) < cone * std::abs(o.front)) depths.push_back(std::abs(o.front));
    }
    for (int side = 0; side < 2; ++side)
      if (label == elbows[side]) {
        const std::vector<Eigen::Vector3d> forearm = {rest.row(elbows[side]).transpose(),
                                                      rest.row(wrists[side]).transpose()};
        int seg;
        double s;
        arm_d.push_back(DistanceToPolyline(forearm, x, &seg, &s));
      }
  }
  if (widths.empty() || depths.empty() || arm_d.empty())
    throw std::invalid_argument(
        "InterpenetrationModel: the template has no vertices labelled spine/chest or elbow");
  model.torso_half_width_m = Percentile(widths, percentile);
  model.torso_half_depth_m = Percentile(depths, percentile);
  model.arm_radius_m = Percentile(arm_d, percentile);

  for (int side = 0; side < 2; ++side) {
    const int sh = shoulders[side], el = elbows[side], wr = wrists[side];
    model.probes.push_back({{sh, 0.5}, {el, 0.5}});
    model.probes.push_back({{el, 1.0}});
    model.probes.push_back({{el, 0.5}, {wr, 0.5}});
    model.probes.push_back({{wr, 1.0}});
    model.probes.push_back({{wr, 1.3}, {el, -0.3}});  // the middle of the hand
  }
  return model;
}

void InterpenetrationModel::ProbeOverlaps(const Eigen::MatrixX3d& joints,
                                          const std::vector<PointJacobian>* djoints,
                                          std::vector<double>* overlaps,
                                          std::vector<Eigen::RowVectorXd>* rows) const {
  const int A = djoints && !djoints->empty() ? static_cast<int>((*djoints)[0].cols()) : 0;
  overlaps->assign(probes.size(), 0.0);
  rows->assign(djoints ? probes.size() : 0, Eigen::RowVectorXd::Zero(A));
  if (probes.empty()) return;
  std::vector<Eigen::Vector3d> axis;
  for (int j : torso_axis) axis.push_back(joints.row(j).transpose());
  const Eigen::Vector3d left = (joints.row(left_shoulder) - joints.row(right_shoulder)).transpose();
  const double a = torso_half_width_m + arm_radius_m, b = torso_half_depth_m + arm_radius_m;
  for (size_t k = 0; k < probes.size(); ++k) {
    const auto& probe = probes[k];
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (const auto& [j, c] : probe) q += c * joints.row(j).transpose();
    const AxisOffset o = OffsetFromAxis(axis, left, q);
    const double rho = std::hypot(o.left / a, o.front / b);  // 1 on the grown tube's surface
    const double overlap = (1 - rho) * b;
    if (!(overlap > 0)) continue;
    (*overlaps)[k] = overlap;
    if (!djoints || rho < 1e-9) continue;
    // d overlap / d q = -b / rho * (left / a^2 * left_dir + front / b^2 * front_dir); the axis
    // point moves with its segment's ends (c = (1 - s) axis[k] + s axis[k + 1]).
    const Eigen::RowVector3d n =
        (-b / rho * (o.left / (a * a) * o.left_dir + o.front / (b * b) * o.front_dir)).transpose();
    PointJacobian dq_minus_dc = PointJacobian::Zero(3, A);
    for (const auto& [j, coeff] : probe) dq_minus_dc += coeff * (*djoints)[j];
    dq_minus_dc -=
        (1 - o.s) * (*djoints)[torso_axis[o.segment]] + o.s * (*djoints)[torso_axis[o.segment + 1]];
    (*rows)[k] = n * dq_minus_dc;
  }
}

double InterpenetrationModel::Evaluate(const Eigen::MatrixX3d& joints,
                                       const std::vector<PointJacobian>* djoints, double weight,
                                       Eigen::MatrixXd* H, Eigen::VectorXd* g) const {
  if (weight <= 0 || probes.empty()) return 0;
  std::vector<double> overlaps;
  std::vector<Eigen::RowVectorXd> rows;
  ProbeOverlaps(joints, djoints, &overlaps, &rows);
  double cost = 0;
  for (size_t k = 0; k < overlaps.size(); ++k) {
    if (!(overlaps[k] > 0)) continue;
    cost += weight * overlaps[k] * overlaps[k];
    if (!djoints) continue;
    H->noalias() += weight * rows[k].transpose() * rows[k];
    g->noalias() += (weight * overlaps[k]) * rows[k].transpose();
  }
  return cost;
}

}  // namespace mvcap
