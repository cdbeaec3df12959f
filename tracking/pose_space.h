#pragma once
/// The pose parameterization of the tracker: root translation and rotation (6 DoF) plus
/// per-joint rotations with anatomical limits over the standard skeleton (37 DoF in all, as in
/// Carranza et al. 2003).
///
/// Joint rotations are rotation vectors in a per-joint orthonormal basis B = [a1 a2 a3] (columns,
/// in the joint's rest frame, which is world-aligned: standard skeletons have identity rest
/// rotations): a3 is the bone direction (joint to its first child at rest), a1 = a3 x f / |..|
/// with f the direction the child moves for positive flexion, a2 = a3 x a1. A joint with k DoF
/// uses the first components of (flex, swing, twist) listed for it; the others stay 0:
///   local_rotation = exp(B * (v1, v2, v3)).
/// The root rotation is a world rotation vector (radians); the root translation is added to the
/// root's rest position (deform/skeleton.h Pose::root_translation), metres.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/skeleton.h"

namespace mvcap {

struct PoseDof {
  enum class Kind { kRootTranslation, kRootRotation, kJointRotation };
  Kind kind = Kind::kJointRotation;
  int joint = 0;      ///< skeleton joint index (the root for root DoFs)
  int component = 0;  ///< 0..2: x/y/z for root DoFs, basis column a1/a2/a3 for joints
  double lower = 0;   ///< limit, radians (metres for translation; +-inf when unlimited)
  double upper = 0;
  std::string name;  ///< "root_tx", "left_knee_flex", ...
};

class PoseSpace {
 public:
  /// The tracker's standard space over a standard-joint skeleton (names as deform/skeleton.h):
  /// root 6, spine 3, chest 3, neck 3, shoulders 3 each, elbows 2 (flex, swing), hips 3,
  /// knees 1 (flex), ankles 2; head, wrists and toes ride rigidly (37 DoF). Throws
  /// std::invalid_argument when a standard joint is missing.
  static PoseSpace Standard(const Skeleton& skeleton);

  int num_dofs() const { return static_cast<int>(dofs_.size()); }
  const std::vector<PoseDof>& dofs() const { return dofs_; }
  const Skeleton& skeleton() const { return skeleton_; }
  /// Basis [a1 a2 a3] of a joint (columns, rest/world frame).
  const Eigen::Matrix3d& basis(int joint) const { return basis_[joint]; }
  /// Index of a DoF by name, or -1.
  int Find(const std::string& name) const;
  /// For each DoF, the joints it moves (its joint and all descendants), as a bit mask over
  /// joints (bit j set).
  const std::vector<uint64_t>& moved_joints() const { return moved_; }

  /// Parameters (#D) to a Pose of the skeleton. Throws std::invalid_argument on a size mismatch.
  Pose ToPose(const Eigen::VectorXd& params) const;
  /// The nearest parameters of a Pose: per joint, the rotation vector expressed in its basis,
  /// keeping only the enabled components (exact for poses inside the space). Not clamped.
  Eigen::VectorXd FromPose(const Pose& pose) const;
  /// Parameters clamped into their limits.
  Eigen::VectorXd Clamp(const Eigen::VectorXd& params) const;
  /// The rest pose: zeros.
  Eigen::VectorXd Zero() const { return Eigen::VectorXd::Zero(num_dofs()); }

 private:
  Skeleton skeleton_;
  std::vector<PoseDof> dofs_;
  std::vector<Eigen::Matrix3d> basis_;
  std::vector<uint64_t> moved_;
};

}  // namespace mvcap
