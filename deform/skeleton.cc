#include "deform/skeleton.h"

#include <array>
#include <stdexcept>

namespace mvcap {
namespace {

const std::array<std::string, kNumStandardJoints>& Names() {
  static const std::array<std::string, kNumStandardJoints> names = {
      "pelvis",        "spine",      "chest",       "neck",           "head",
      "left_shoulder", "left_elbow", "left_wrist",  "right_shoulder", "right_elbow",
      "right_wrist",   "left_hip",   "left_knee",   "left_ankle",     "left_toe",
      "right_hip",     "right_knee", "right_ankle", "right_toe"};
  return names;
}

constexpr std::array<int, kNumStandardJoints> kParents = {-1, 0, 1,  2,  3,  2, 5,  6,  2, 8,
                                                          9,  0, 11, 12, 13, 0, 15, 16, 17};

}  // namespace

const std::string& StandardJointName(int index) {
  if (index < 0 || index >= kNumStandardJoints)
    throw std::invalid_argument("standard joint index out of range");
  return Names()[index];
}

int StandardJointParent(int index) {
  if (index < 0 || index >= kNumStandardJoints)
    throw std::invalid_argument("standard joint index out of range");
  return kParents[index];
}

int FindStandardJoint(const std::string& name) {
  for (int i = 0; i < kNumStandardJoints; ++i)
    if (Names()[i] == name) return i;
  return -1;
}

int Skeleton::Find(const std::string& name) const {
  for (int i = 0; i < num_joints(); ++i)
    if (names[i] == name) return i;
  return -1;
}

void Skeleton::Check() const {
  if (parents.size() != names.size() || rest_offsets.size() != names.size())
    throw std::invalid_argument("Skeleton: names, parents and rest_offsets differ in size");
  for (int i = 0; i < num_joints(); ++i) {
    if (parents[i] >= i) throw std::invalid_argument("Skeleton: parent after child: " + names[i]);
    if (i > 0 && parents[i] < 0) throw std::invalid_argument("Skeleton: second root: " + names[i]);
  }
}

Eigen::MatrixX3d Skeleton::RestPositions() const {
  Eigen::MatrixX3d p(num_joints(), 3);
  for (int i = 0; i < num_joints(); ++i) {
    const Eigen::Vector3d parent =
        parents[i] < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(p.row(parents[i]).transpose());
    p.row(i) = (parent + rest_offsets[i]).transpose();
  }
  return p;
}

Skeleton MakeStandardSkeleton(const Eigen::MatrixX3d& rest_positions) {
  if (rest_positions.rows() != kNumStandardJoints)
    throw std::invalid_argument("MakeStandardSkeleton: need 19 joint positions");
  Skeleton s;
  for (int i = 0; i < kNumStandardJoints; ++i) {
    s.names.push_back(Names()[i]);
    s.parents.push_back(kParents[i]);
    const Eigen::Vector3d p = rest_positions.row(i).transpose();
    s.rest_offsets.push_back(
        kParents[i] < 0 ? p : Eigen::Vector3d(p - rest_positions.row(kParents[i]).transpose()));
  }
  return s;
}

Pose Pose::Rest(int num_joints) {
  Pose p;
  p.local_rotations.assign(num_joints, Eigen::Quaterniond::Identity());
  return p;
}

std::vector<Eigen::Isometry3d> ForwardKinematics(const Skeleton& skeleton, const Pose& pose) {
  skeleton.Check();
  if (static_cast<int>(pose.local_rotations.size()) != skeleton.num_joints())
    throw std::invalid_argument("ForwardKinematics: pose has the wrong number of joints");
  std::vector<Eigen::Isometry3d> world_from_joint(skeleton.num_joints());
  for (int i = 0; i < skeleton.num_joints(); ++i) {
    Eigen::Isometry3d parent_from_joint = Eigen::Isometry3d::Identity();
    parent_from_joint.linear() = pose.local_rotations[i].normalized().toRotationMatrix();
    if (skeleton.parents[i] < 0) {
      parent_from_joint.translation() = skeleton.rest_offsets[i] + pose.root_translation;
      world_from_joint[i] = parent_from_joint;
    } else {
      parent_from_joint.translation() = skeleton.rest_offsets[i];
      world_from_joint[i] = world_from_joint[skeleton.parents[i]] * parent_from_joint;
    }
  }
  return world_from_joint;
}

std::vector<Eigen::Isometry3d> SkinningTransforms(const Skeleton& skeleton, const Pose& pose) {
  const std::vector<Eigen::Isometry3d> posed = ForwardKinematics(skeleton, pose);
  const Eigen::MatrixX3d rest = skeleton.RestPositions();
  std::vector<Eigen::Isometry3d> out(posed.size());
  for (size_t i = 0; i < posed.size(); ++i) {
    Eigen::Isometry3d joint_from_world_rest = Eigen::Isometry3d::Identity();
    joint_from_world_rest.translation() = -rest.row(static_cast<Eigen::Index>(i)).transpose();
    out[i] = posed[i] * joint_from_world_rest;
  }
  return out;
}

Eigen::MatrixX3d JointPositions(const Skeleton& skeleton, const Pose& pose) {
  const std::vector<Eigen::Isometry3d> posed = ForwardKinematics(skeleton, pose);
  Eigen::MatrixX3d p(posed.size(), 3);
  for (size_t i = 0; i < posed.size(); ++i)
    p.row(static_cast<Eigen::Index>(i)) = posed[i].translation().transpose();
  return p;
}

}  // namespace mvcap
