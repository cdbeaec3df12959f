#pragma once
/// Recognizes the standard joints (deform/skeleton.h) in the joint names of motion-capture
/// skeletons: CMU's BVH conversions ("LeftShoulder", "LeftHip", "LeftToe", "lowerback"),
/// Daz/Poser ("lShldr", "rThigh", "hip", "abdomen"), Mixamo ("mixamorig:LeftArm"), and
/// Blender-style suffixes ("upper_arm.L", "thigh_r").

#include <string>
#include <vector>

namespace mvcap {

/// Side of a joint name: -1 none, 0 left, 1 right, and its base (lower case, alphanumerics
/// only): "LeftForeArm" -> (0, "forearm"), "lShldr" -> (0, "shldr"), "thigh.R" -> (1, "thigh"),
/// "Hips" -> (-1, "hips").
struct JointNameParts {
  int side = -1;
  std::string base;
};
JointNameParts SplitJointName(const std::string& name);

/// For each standard joint (kNumStandardJoints entries) the index into `names` of the joint
/// that plays its role, or -1: the pelvis is the root (`parents[j] < 0`); other joints match a
/// base in priority order ("wrist" before "hand"), the first such joint in file order winning.
/// `parents` has one entry per name (-1 for a root). The toes map to the first joint whose base
/// names a toe; a skeleton without toe joints (Daz) has -1 there.
std::vector<int> MatchStandardJoints(const std::vector<std::string>& names,
                                     const std::vector<int>& parents);

}  // namespace mvcap
