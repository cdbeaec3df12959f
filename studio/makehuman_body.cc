#include "studio/makehuman_body.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "deform/obj_file.h"

namespace fs = std::filesystem;

namespace mvcap {
namespace {

using J = StandardJoint;

/// MakeHuman's frame to the world's: x_w = -x, y_w = z, z_w = y, decimetres to metres.
Eigen::Vector3d ToWorld(const Eigen::Vector3d& x) {
  return 0.1 * Eigen::Vector3d(-x.x(), x.z(), x.y());
}

/// The MakeHuman bone whose head is each standard joint ("%" = side suffix L or R).
const std::vector<std::pair<J, std::string>>& JointBones() {
  static const std::vector<std::pair<J, std::string>> bones = {{J::kPelvis, "root"},
                                                               {J::kSpine, "spine04"},
                                                               {J::kChest, "spine02"},
                                                               {J::kNeck, "neck01"},
                                                               {J::kHead, "head"},
                                                               {J::kLeftShoulder, "upperarm01.L"},
                                                               {J::kLeftElbow, "lowerarm01.L"},
                                                               {J::kLeftWrist, "wrist.L"},
                                                               {J::kRightShoulder, "upperarm01.R"},
                                                               {J::kRightElbow, "lowerarm01.R"},
                                                               {J::kRightWrist, "wrist.R"},
                                                               {J::kLeftHip, "upperleg01.L"},
                                                               {J::kLeftKnee, "lowerleg01.L"},
                                                               {J::kLeftAnkle, "foot.L"},
                                                               {J::kLeftToe, "toe3-1.L"},
                                                               {J::kRightHip, "upperleg01.R"},
                                                               {J::kRightKnee, "lowerleg01.R"},
                                                               {J::kRightAnkle, "foot.R"},
                                                               {J::kRightToe, "toe3-1.R"}};
  return bones;
}

struct Obj {
  std::vector<Eigen::Vector3d> V;  // MakeHuman frame, every vertex of the file
  std::vector<Eigen::Vector3i> F;  // group `body` only, triangulated
};

// MakeHuman's base.obj: every vertex, and the faces of group `body` triangulated as fans.
bool ReadObj(const fs::path& path, Obj* obj, std::string* error) {
  ObjPolygons file;
  if (!ReadObjFile(path.string(), &file, error)) return false;
  obj->V = std::move(file.vertices);
  for (size_t f = 0; f < file.faces.size(); ++f) {
    if (file.face_group[f] != "body") continue;
    const std::vector<int>& idx = file.faces[f];
    for (size_t k = 1; k + 1 < idx.size(); ++k) obj->F.emplace_back(idx[0], idx[k], idx[k + 1]);
  }
  if (obj->F.empty()) *error = path.string() + ": no faces in group body";
  return !obj->F.empty();
}

bool ReadJson(const fs::path& path, nlohmann::json* j, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path.string() + ": cannot open";
    return false;
  }
  *j = nlohmann::json::parse(in, nullptr, false);
  if (j->is_discarded()) *error = path.string() + ": not JSON";
  return !j->is_discarded();
}

/// The standard joint each MakeHuman bone's weights go to: its own, or its nearest ancestor's.
bool BoneJoints(const nlohmann::json& bones, std::map<std::string, int>* joint_of,
                std::string* error) {
  std::map<std::string, int> own;
  for (const auto& [joint, bone] : JointBones()) own[bone] = static_cast<int>(joint);
  for (const auto& [name, bone] : bones.items()) {
    std::string b = name;
    int hops = 0;
    while (!own.count(b)) {
      const nlohmann::json& parent = bones[b]["parent"];
      if (parent.is_null() || ++hops > 100) {
        *error = "bone " + name + " has no standard ancestor";
        return false;
      }
      b = parent.get<std::string>();
    }
    // Toes: every toe bone goes to the toe joint, not only toe3-1's chain.
    const bool toe = name.rfind("toe", 0) == 0;
    const bool left = name.size() > 2 && name.substr(name.size() - 2) == ".L";
    (*joint_of)[name] = toe ? static_cast<int>(left ? J::kLeftToe : J::kRightToe) : own[b];
  }
  return true;
}

}  // namespace

bool ReadMakeHumanBody(const std::string& dir_name, SkinnedMesh* body, std::string* error) {
  const fs::path dir(dir_name);
  Obj obj;
  nlohmann::json skel, weights;
  if (!ReadObj(dir / "base.obj", &obj, error) || !ReadJson(dir / "default.mhskel", &skel, error) ||
      !ReadJson(dir / "default_weights.mhw", &weights, error))
    return false;
  const fs::path skel_path = dir / "default.mhskel";
  // Standard joints: the mean of each head's helper vertices.
  Eigen::MatrixX3d joints(kNumStandardJoints, 3);
  for (const auto& [joint, bone] : JointBones()) {
    if (!skel["bones"].contains(bone)) {
      *error = skel_path.string() + ": no bone " + bone;
      return false;
    }
    const std::string head = skel["bones"][bone]["head"];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const auto& verts = skel["joints"][head];
    for (int v : verts) sum += obj.V.at(v);
    joints.row(static_cast<int>(joint)) =
        ToWorld(sum / std::max<size_t>(1, verts.size())).transpose();
  }
  std::map<std::string, int> joint_of;
  if (!BoneJoints(skel["bones"], &joint_of, error)) {
    *error = skel_path.string() + ": " + *error;
    return false;
  }
  // Keep the vertices of `body` faces.
  std::vector<int> new_index(obj.V.size(), -1);
  std::vector<int> kept;
  for (const Eigen::Vector3i& f : obj.F)
    for (int k = 0; k < 3; ++k)
      if (new_index[f[k]] < 0)
        new_index[f[k]] = static_cast<int>(kept.size()), kept.push_back(f[k]);
  const int n = static_cast<int>(kept.size());
  body->mesh.V.resize(n, 3);
  for (int i = 0; i < n; ++i) body->mesh.V.row(i) = ToWorld(obj.V[kept[i]]).transpose();
  body->mesh.F.resize(static_cast<Eigen::Index>(obj.F.size()), 3);
  for (size_t f = 0; f < obj.F.size(); ++f)
    for (int k = 0; k < 3; ++k) body->mesh.F(f, k) = new_index[obj.F[f][k]];
  // Weights per vertex and standard joint.
  std::vector<std::map<int, double>> w(n);
  for (const auto& [bone, list] : weights["weights"].items()) {
    if (!joint_of.count(bone)) continue;
    for (const auto& pair : list) {
      const int v = pair[0];
      if (v >= 0 && v < static_cast<int>(new_index.size()) && new_index[v] >= 0)
        w[new_index[v]][joint_of[bone]] += pair[1].get<double>();
    }
  }
  body->weight_joints = Eigen::MatrixX4i::Constant(n, kMaxSkinInfluences, -1);
  body->weights = Eigen::MatrixX4d::Zero(n, kMaxSkinInfluences);
  body->labels.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> sorted;
    for (const auto& [j, v] : w[i]) sorted.emplace_back(v, j);
    std::sort(sorted.begin(), sorted.end(), std::greater<>());
    if (sorted.empty()) {  // unweighted: rides with the nearest joint
      int best = 0;
      for (int j = 1; j < kNumStandardJoints; ++j)
        if ((joints.row(j) - body->mesh.V.row(i)).norm() <
            (joints.row(best) - body->mesh.V.row(i)).norm())
          best = j;
      sorted.emplace_back(1.0, best);
    }
    sorted.resize(std::min<size_t>(sorted.size(), kMaxSkinInfluences));
    double total = 0;
    for (const auto& s : sorted) total += s.first;
    for (size_t k = 0; k < sorted.size(); ++k) {
      body->weight_joints(i, k) = sorted[k].second;
      body->weights(i, k) = sorted[k].first / total;
    }
    body->labels[i] = sorted[0].second;
  }
  // Soles on the floor, pelvis over the origin.
  const Eigen::RowVector3d shift(-joints(0, 0), -joints(0, 1), -body->mesh.V.col(2).minCoeff());
  body->mesh.V.rowwise() += shift;
  joints.rowwise() += shift;
  body->skeleton = MakeStandardSkeleton(joints);
  body->Check();
  return true;
}

}  // namespace mvcap
