#include "deform/joint_names.h"

#include <algorithm>
#include <cctype>

#include "deform/skeleton.h"

namespace mvcap {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Alnum(const std::string& s) {
  std::string out;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c))) out += c;
  return out;
}

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

struct Role {
  int joint;                       // standard joint (left one for sided roles)
  std::vector<std::string> bases;  // priority order
};

const std::vector<Role>& CentralRoles() {
  static const std::vector<Role> roles = {
      {static_cast<int>(StandardJoint::kSpine),
       {"spine", "abdomen", "lowerback", "spine1", "spine01"}},
      {static_cast<int>(StandardJoint::kChest),
       {"chest", "spine2", "upperchest", "thorax", "chest2"}},
      {static_cast<int>(StandardJoint::kNeck), {"neck", "lowerneck", "neck1"}},
      {static_cast<int>(StandardJoint::kHead), {"head"}},
  };
  return roles;
}

// Mixamo's "LeftShoulder" is the clavicle and its "LeftArm" the upper arm; CMU's "LeftShoulder"
// is the upper arm (it has no "arm"): "arm" comes first.
const std::vector<Role>& SidedRoles() {
  static const std::vector<Role> roles = {
      {static_cast<int>(StandardJoint::kLeftShoulder),
       {"upperarm", "arm", "shldr", "humerus", "shoulder"}},
      {static_cast<int>(StandardJoint::kLeftElbow), {"elbow", "forearm", "lowerarm", "radius"}},
      {static_cast<int>(StandardJoint::kLeftWrist), {"wrist", "hand"}},
      {static_cast<int>(StandardJoint::kLeftHip), {"hip", "thigh", "upleg", "upperleg", "femur"}},
      {static_cast<int>(StandardJoint::kLeftKnee),
       {"knee", "shin", "leg", "lowerleg", "calf", "tibia"}},
      {static_cast<int>(StandardJoint::kLeftAnkle), {"ankle", "foot"}},
      {static_cast<int>(StandardJoint::kLeftToe), {"toe", "toebase", "toes", "ball"}},
  };
  return roles;
}

int RightOf(int left_joint) {
  return left_joint <= static_cast<int>(StandardJoint::kLeftWrist) ? left_joint + 3
                                                                   : left_joint + 4;
}

}  // namespace

JointNameParts SplitJointName(const std::string& raw) {
  std::string s = raw;
  const size_t colon = s.rfind(':');
  if (colon != std::string::npos) s = s.substr(colon + 1);
  JointNameParts parts;
  // Daz/Poser camel case: "lShldr", "rThigh" (a lower-case l/r then an upper-case letter).
  if (s.size() >= 3 && (s[0] == 'l' || s[0] == 'r') &&
      std::isupper(static_cast<unsigned char>(s[1]))) {
    parts.side = s[0] == 'l' ? 0 : 1;
    parts.base = Lower(Alnum(s.substr(1)));
    return parts;
  }
  std::string t = Lower(s);
  // Suffixes ".l", "_r", " l".
  if (t.size() >= 3 && (t.back() == 'l' || t.back() == 'r') &&
      (t[t.size() - 2] == '.' || t[t.size() - 2] == '_' || t[t.size() - 2] == ' ')) {
    parts.side = t.back() == 'l' ? 0 : 1;
    parts.base = Alnum(t.substr(0, t.size() - 2));
    return parts;
  }
  if (StartsWith(t, "left")) {
    parts.side = 0;
    t = t.substr(4);
  } else if (StartsWith(t, "right")) {
    parts.side = 1;
    t = t.substr(5);
  } else if (t.size() >= 3 && (t[0] == 'l' || t[0] == 'r') &&
             (t[1] == '_' || t[1] == '.' || t[1] == ' ')) {
    parts.side = t[0] == 'l' ? 0 : 1;
    t = t.substr(2);
  }
  parts.base = Alnum(t);
  return parts;
}

std::vector<int> MatchStandardJoints(const std::vector<std::string>& names,
                                     const std::vector<int>& parents) {
  std::vector<int> match(kNumStandardJoints, -1);
  const int J = static_cast<int>(names.size());
  for (int j = 0; j < J; ++j)
    if (parents[j] < 0) {
      match[static_cast<int>(StandardJoint::kPelvis)] = j;
      break;
    }
  std::vector<JointNameParts> parts;
  for (const auto& n : names) parts.push_back(SplitJointName(n));
  auto find = [&](const std::vector<std::string>& bases, int side) {
    for (const std::string& b : bases)
      for (int j = 0; j < J; ++j)
        if (parents[j] >= 0 && parts[j].side == side && parts[j].base == b) return j;
    return -1;
  };
  for (const Role& r : CentralRoles()) match[r.joint] = find(r.bases, -1);
  for (const Role& r : SidedRoles()) {
    match[r.joint] = find(r.bases, 0);
    match[RightOf(r.joint)] = find(r.bases, 1);
  }
  return match;
}

}  // namespace mvcap
