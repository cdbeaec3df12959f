#include "tracking/pose_space.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mvcap {
namespace {

Eigen::Quaterniond ExpMap(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12)
    return Eigen::Quaterniond(1, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

Eigen::Vector3d LogMap(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() / s * angle;
}

struct JointSpec {
  const char* joint;
  const char* child;  // bone direction target; nullptr = world up
  Eigen::Vector3d flex_direction;
  int num;  // DoFs
  double lo[3], hi[3];
};

constexpr double kDeg = M_PI / 180.0;

}  // namespace

int PoseSpace::Find(const std::string& name) const {
  for (int i = 0; i < num_dofs(); ++i)
    if (dofs_[i].name == name) return i;
  return -1;
}

PoseSpace PoseSpace::Standard(const Skeleton& skeleton) {
  skeleton.Check();
  PoseSpace space;
  space.skeleton_ = skeleton;
  const int nj = skeleton.num_joints();
  if (nj > 64) throw std::invalid_argument("PoseSpace: at most 64 joints");
  const Eigen::MatrixX3d rest = skeleton.RestPositions();
  space.basis_.assign(nj, Eigen::Matrix3d::Identity());
  const int root = 0;
  const double inf = std::numeric_limits<double>::infinity();
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    PoseDof d;
    d.kind = PoseDof::Kind::kRootTranslation;
    d.joint = root;
    d.component = k;
    d.lower = -inf;
    d.upper = inf;
    d.name = std::string("root_t") + axes[k];
    space.dofs_.push_back(d);
  }
  for (int k = 0; k < 3; ++k) {
    PoseDof d;
    d.kind = PoseDof::Kind::kRootRotation;
    d.joint = root;
    d.component = k;
    d.lower = -inf;
    d.upper = inf;
    d.name = std::string("root_r") + axes[k];
    space.dofs_.push_back(d);
  }
  const Eigen::Vector3d fwd(0, 1, 0), back(0, -1, 0), up(0, 0, 1);
  // flex, swing, twist limits in degrees.
  const JointSpec specs[] = {
      {"spine", "chest", fwd, 3, {-30, -30, -35}, {50, 30, 35}},
      {"chest", "neck", fwd, 3, {-25, -25, -35}, {40, 25, 35}},
      {"neck", "head", fwd, 3, {-45, -40, -70}, {50, 40, 70}},
      {"left_shoulder", "left_elbow", fwd, 3, {-70, -130, -90}, {170, 130, 90}},
      {"right_shoulder", "right_elbow", fwd, 3, {-70, -130, -90}, {170, 130, 90}},
      {"left_elbow", "left_wrist", fwd, 2, {-5, -25, 0}, {150, 25, 0}},
      {"right_elbow", "right_wrist", fwd, 2, {-5, -25, 0}, {150, 25, 0}},
      {"left_hip", "left_knee", fwd, 3, {-40, -50, -50}, {130, 50, 50}},
      {"right_hip", "right_knee", fwd, 3, {-40, -50, -50}, {130, 50, 50}},
      {"left_knee", "left_ankle", back, 1, {-5, 0, 0}, {150, 0, 0}},
      {"right_knee", "right_ankle", back, 1, {-5, 0, 0}, {150, 0, 0}},
      {"left_ankle", "left_toe", up, 2, {-50, -30, 0}, {40, 30, 0}},
      {"right_ankle", "right_toe", up, 2, {-50, -30, 0}, {40, 30, 0}},
  };
  const char* comp_names[3] = {"flex", "swing", "twist"};
  for (const JointSpec& s : specs) {
    const int j = skeleton.Find(s.joint);
    const int c = skeleton.Find(s.child);
    if (j < 0 || c < 0)
      throw std::invalid_argument(std::string("PoseSpace: skeleton lacks joint ") +
                                  (j < 0 ? s.joint : s.child));
    Eigen::Vector3d a3 = (rest.row(c) - rest.row(j)).transpose();
    if (a3.norm() < 1e-9) a3 = up;
    a3.normalize();
    Eigen::Vector3d a1 = a3.cross(s.flex_direction);
    if (a1.norm() < 1e-6) a1 = a3.cross(Eigen::Vector3d(1, 0, 0));
    a1.normalize();
    // Positive rotation about a1 moves the child towards f: a1 x a3 = f (projected).
    if (a1.cross(a3).dot(s.flex_direction) < 0) a1 = -a1;
    const Eigen::Vector3d a2 = a3.cross(a1).normalized();
    space.basis_[j].col(0) = a1;
    space.basis_[j].col(1) = a2;
    space.basis_[j].col(2) = a3;
    for (int k = 0; k < s.num; ++k) {
      PoseDof d;
      d.kind = PoseDof::Kind::kJointRotation;
      d.joint = j;
      d.component = k;
      d.lower = s.lo[k] * kDeg;
      d.upper = s.hi[k] * kDeg;
      d.name = std::string(s.joint) + "_" + comp_names[k];
      space.dofs_.push_back(d);
    }
  }
  // Joints moved by each DoF.
  std::vector<uint64_t> subtree(nj, 0);
  for (int j = nj - 1; j >= 0; --j) {
    subtree[j] |= uint64_t{1} << j;
    if (skeleton.parents[j] >= 0) subtree[skeleton.parents[j]] |= subtree[j];
  }
  for (const PoseDof& d : space.dofs_) space.moved_.push_back(subtree[d.joint]);
  return space;
}

Pose PoseSpace::ToPose(const Eigen::VectorXd& params) const {
  if (params.size() != num_dofs()) throw std::invalid_argument("PoseSpace::ToPose: wrong size");
  const int nj = skeleton_.num_joints();
  std::vector<Eigen::Vector3d> v(nj, Eigen::Vector3d::Zero());
  Pose pose = Pose::Rest(nj);
  Eigen::Vector3d root_rot = Eigen::Vector3d::Zero();
  for (int i = 0; i < num_dofs(); ++i) {
    const PoseDof& d = dofs_[i];
    switch (d.kind) {
      case PoseDof::Kind::kRootTranslation:
        pose.root_translation[d.component] = params[i];
        break;
      case PoseDof::Kind::kRootRotation:
        root_rot[d.component] = params[i];
        break;
      case PoseDof::Kind::kJointRotation:
        v[d.joint][d.component] = params[i];
        break;
    }
  }
  for (int j = 0; j < nj; ++j) {
    if (j == 0) continue;
    if (!v[j].isZero()) pose.local_rotations[j] = ExpMap(basis_[j] * v[j]);
  }
  // The root's own rotation: the root joint has no basis DoFs.
  pose.local_rotations[0] = ExpMap(root_rot);
  return pose;
}

Eigen::VectorXd PoseSpace::FromPose(const Pose& pose) const {
  const int nj = skeleton_.num_joints();
  if (static_cast<int>(pose.local_rotations.size()) != nj)
    throw std::invalid_argument("PoseSpace::FromPose: pose has the wrong number of joints");
  Eigen::VectorXd p = Zero();
  std::vector<Eigen::Vector3d> v(nj);
  for (int j = 0; j < nj; ++j) v[j] = basis_[j].transpose() * LogMap(pose.local_rotations[j]);
  const Eigen::Vector3d root_rot = LogMap(pose.local_rotations[0]);
  for (int i = 0; i < num_dofs(); ++i) {
    const PoseDof& d = dofs_[i];
    switch (d.kind) {
      case PoseDof::Kind::kRootTranslation:
        p[i] = pose.root_translation[d.component];
        break;
      case PoseDof::Kind::kRootRotation:
        p[i] = root_rot[d.component];
        break;
      case PoseDof::Kind::kJointRotation:
        p[i] = v[d.joint][d.component];
        break;
    }
  }
  return p;
}

Eigen::VectorXd PoseSpace::Clamp(const Eigen::VectorXd& params) const {
  if (params.size() != num_dofs()) throw std::invalid_argument("PoseSpace::Clamp: wrong size");
  Eigen::VectorXd p = params;
  for (int i = 0; i < num_dofs(); ++i)
    p[i] = std::min(dofs_[i].upper, std::max(dofs_[i].lower, p[i]));
  return p;
}

}  // namespace mvcap
