#pragma once
/// Kinematic skeletons and poses (docs/conventions.md, "Skeletons and joints").

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace mvcap {

/// The standard joint set every skeleton maps to, in this order (parents before children).
enum class StandardJoint : int {
  kPelvis,
  kSpine,
  kChest,
  kNeck,
  kHead,
  kLeftShoulder,
  kLeftElbow,
  kLeftWrist,
  kRightShoulder,
  kRightElbow,
  kRightWrist,
  kLeftHip,
  kLeftKnee,
  kLeftAnkle,
  kLeftToe,
  kRightHip,
  kRightKnee,
  kRightAnkle,
  kRightToe,
};
constexpr int kNumStandardJoints = 19;

/// Name of a standard joint ("pelvis", "left_elbow", ...).
const std::string& StandardJointName(int index);
/// Parent of a standard joint, -1 for the pelvis.
int StandardJointParent(int index);
/// Index of a standard joint name, or -1.
int FindStandardJoint(const std::string& name);

/// A joint hierarchy with rest offsets. Joints are ordered so parents come before children.
struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;                   ///< -1 for the root
  std::vector<Eigen::Vector3d> rest_offsets;  ///< joint position in the parent frame at rest, m;
                                              ///< for the root: its rest position in world

  int num_joints() const { return static_cast<int>(names.size()); }
  int Find(const std::string& name) const;
  /// Throws std::invalid_argument if sizes differ or a parent does not precede its child.
  void Check() const;
  /// Joint positions at rest, world frame, #J x 3.
  Eigen::MatrixX3d RestPositions() const;
};

/// The standard-joint skeleton with the given rest joint positions (world, #19 x 3).
Skeleton MakeStandardSkeleton(const Eigen::MatrixX3d& rest_positions);

/// A pose: root translation added to the root's rest position, and per-joint local rotations
/// (parent frame, applied about the joint's rest position). Identity everywhere is the rest pose.
struct Pose {
  Eigen::Vector3d root_translation = Eigen::Vector3d::Zero();
  std::vector<Eigen::Quaterniond> local_rotations;  ///< one per joint

  static Pose Rest(int num_joints);
};

/// Forward kinematics: world_from_joint for every joint (rotation = accumulated local rotations,
/// translation = the joint's world position).
std::vector<Eigen::Isometry3d> ForwardKinematics(const Skeleton& skeleton, const Pose& pose);

/// Skinning transforms: world_from_joint(pose) * joint_from_world(rest), one per joint. A rest
/// point x rides with joint j as SkinningTransforms[j] * x.
std::vector<Eigen::Isometry3d> SkinningTransforms(const Skeleton& skeleton, const Pose& pose);

/// Joint positions for a pose, world #J x 3.
Eigen::MatrixX3d JointPositions(const Skeleton& skeleton, const Pose& pose);

}  // namespace mvcap
