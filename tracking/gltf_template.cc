#include "tracking/gltf_template.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/glb_buffer.h"
#include "core/gltf_file.h"
#include "deform/gltf_axes.h"

namespace mvcap {
namespace {

// WorldFromGltf (deform/gltf_axes.h) as a matrix.
Eigen::Matrix3d WorldFromGltfMatrix() {
  Eigen::Matrix3d m;
  for (int c = 0; c < 3; ++c) m.col(c) = WorldFromGltf(Eigen::Vector3d::Unit(c));
  return m;
}

// The template's rotation from the file's glTF frame into mvcap's world: WorldFromGltf, then half
// a turn about z when the performer would face -y (left side on +x), as glTF-spec (+z front) and
// Mixamo rigs do, so that every template faces +y (docs/conventions.md, "glTF axes").
// `left_minus_right_in_gltf` points from the performer's right side to their left (glTF frame).
Eigen::Matrix3d TemplateWorldFromGltf(const Eigen::Vector3d& left_minus_right_in_gltf) {
  const Eigen::Matrix3d world_from_gltf = WorldFromGltfMatrix();
  const Eigen::Vector3d across = world_from_gltf * left_minus_right_in_gltf;
  const Eigen::Vector3d front = across.cross(Eigen::Vector3d::UnitZ());
  if (front.y() >= 0) return world_from_gltf;
  return Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix() * world_from_gltf;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

// Splits a bone name into side (-1 none, 0 left, 1 right) and a base with separators removed:
// "mixamorig:LeftForeArm" -> (left, "forearm"); "DEF-upper_arm.L" -> (left, "upperarm");
// "spine.003" -> (none, "spine003"); "upper_arm.L.001" -> (left, "upperarm001").
std::pair<int, std::string> SplitBoneName(const std::string& name) {
  std::string s = name;
  const size_t colon = s.rfind(':');
  if (colon != std::string::npos) s = s.substr(colon + 1);
  s = Lower(s);
  for (const char* prefix : {"def-", "org-", "mch-", "def_", "bip01 ", "bip01_", "armature_"})
    if (StartsWith(s, prefix)) s = s.substr(std::strlen(prefix));
  int side = -1;
  std::string digits;
  // Suffix side: "<base>.l", "<base>_r", "<base> l", optionally followed by ".001".
  {
    std::string t = s;
    const size_t dot = t.rfind('.');
    if (dot != std::string::npos && dot + 1 < t.size() &&
        std::all_of(t.begin() + static_cast<long>(dot) + 1, t.end(),
                    [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }) &&
        dot >= 2 && (t[dot - 1] == 'l' || t[dot - 1] == 'r') &&
        (t[dot - 2] == '.' || t[dot - 2] == '_' || t[dot - 2] == ' ')) {
      digits = t.substr(dot + 1);
      t = t.substr(0, dot);
    }
    if (t.size() >= 3 && (t.back() == 'l' || t.back() == 'r') &&
        (t[t.size() - 2] == '.' || t[t.size() - 2] == '_' || t[t.size() - 2] == ' ')) {
      side = t.back() == 'l' ? 0 : 1;
      s = t.substr(0, t.size() - 2) + digits;
    }
  }
  if (side < 0) {
    if (StartsWith(s, "left")) {
      side = 0;
      s = s.substr(4);
    } else if (StartsWith(s, "right")) {
      side = 1;
      s = s.substr(5);
    } else if (s.size() >= 3 && (s[0] == 'l' || s[0] == 'r') &&
               (s[1] == '_' || s[1] == '.' || s[1] == ' ')) {
      side = s[0] == 'l' ? 0 : 1;
      s = s.substr(2);
    }
  }
  std::string base;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c))) base += c;
  return {side, base};
}

struct Candidates {
  StandardJoint joint;
  std::vector<std::string> bases;  // in priority order
};

// Central joints (no side).
const std::vector<Candidates>& CentralTable(bool rigify) {
  using J = StandardJoint;
  static const std::vector<Candidates> generic = {
      {J::kPelvis, {"pelvis", "hips", "hip"}},
      {J::kSpine, {"spine", "spine01", "abdomen", "lowerback", "spine1"}},
      {J::kChest, {"chest", "upperchest", "spine2", "spine02", "thorax", "spine1", "spine3"}},
      {J::kNeck, {"neck", "neck1", "neck01"}},
      {J::kHead, {"head"}},
  };
  static const std::vector<Candidates> rig = {
      {J::kPelvis, {"spine", "pelvis", "hips"}},    {J::kSpine, {"spine001"}},
      {J::kChest, {"spine002", "spine003"}},        {J::kNeck, {"spine004", "neck"}},
      {J::kHead, {"spine006", "spine005", "head"}},
  };
  return rigify ? rig : generic;
}

// Sided joints, by their left joint (SidedJoint gives the right one).
const std::vector<Candidates>& SidedTable() {
  using J = StandardJoint;
  static const std::vector<Candidates> table = {
      {J::kLeftShoulder, {"upperarm", "arm", "shoulder"}},
      {J::kLeftElbow, {"forearm", "lowerarm", "elbow"}},
      {J::kLeftWrist, {"hand", "wrist"}},
      {J::kLeftHip, {"thigh", "upleg", "upperleg", "hip"}},
      {J::kLeftKnee, {"shin", "leg", "lowerleg", "calf", "knee"}},
      {J::kLeftAnkle, {"foot", "ankle"}},
      {J::kLeftToe, {"toe", "toebase", "toes", "ball"}},
  };
  return table;
}

// The joint of side `side` (0 left, 1 right) of the left joint `left`: the right arm follows
// the left arm in StandardJoint, the right leg the left leg.
StandardJoint SidedJoint(StandardJoint left, int side) {
  if (side == 0) return left;
  const bool arm = static_cast<int>(left) <= static_cast<int>(StandardJoint::kLeftWrist);
  const StandardJoint first_left = arm ? StandardJoint::kLeftShoulder : StandardJoint::kLeftHip;
  const StandardJoint first_right = arm ? StandardJoint::kRightShoulder : StandardJoint::kRightHip;
  return static_cast<StandardJoint>(static_cast<int>(left) + static_cast<int>(first_right) -
                                    static_cast<int>(first_left));
}

// Largest vertex coordinate accepted after skinning (m).
constexpr double kMaxPosition = 1e6;

Eigen::Matrix4d LocalMatrix(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = node.matrix[static_cast<size_t>(c * 4 + r)];
    return m;
  }
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), s = Eigen::Vector3d::Ones();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (node.translation.size() == 3)
    t << node.translation[0], node.translation[1], node.translation[2];
  if (node.scale.size() == 3) s << node.scale[0], node.scale[1], node.scale[2];
  if (node.rotation.size() == 4)  // glTF order x, y, z, w
    q = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2])
            .normalized();
  m.topLeftCorner<3, 3>() = q.toRotationMatrix() * s.asDiagonal();
  m.topRightCorner<3, 1>() = t;
  return m;
}

bool Fail(std::string* error, const std::string& message) {
  if (error) *error = message;
  return false;
}

}  // namespace

void GltfTemplateOptions::Check() const {
  if (!std::isfinite(weld_tolerance_m))
    throw std::invalid_argument("GltfTemplateOptions: weld_tolerance_m must be finite");
  if (!(min_weight >= 0 && min_weight < 0.25))
    throw std::invalid_argument("GltfTemplateOptions: min_weight must be in [0, 0.25)");
}

std::string GltfTemplateReport::BriefReport() const {
  std::ostringstream os;
  os << "glTF template node '" << node_name << "': " << vertices << " vertices (" << gltf_vertices
     << " in the file), " << triangles << " triangles, " << bone_names.size() << " bones ("
     << unmapped_bones << " folded into mapped ancestors), height " << height_m << " m";
  return os.str();
}

int StandardJointForBoneName(const std::string& bone_name, bool rigify, int* priority) {
  const auto [side, base] = SplitBoneName(bone_name);
  // The standard names themselves ("left_elbow" -> (left, "elbow"), "pelvis").
  if (side < 0) {
    for (const Candidates& c : CentralTable(rigify))
      for (size_t k = 0; k < c.bases.size(); ++k)
        if (c.bases[k] == base) {
          if (priority) *priority = static_cast<int>(k);
          return static_cast<int>(c.joint);
        }
    return -1;
  }
  for (const Candidates& c : SidedTable())
    for (size_t k = 0; k < c.bases.size(); ++k)
      if (c.bases[k] == base) {
        if (priority) *priority = static_cast<int>(k);
        return static_cast<int>(SidedJoint(c.joint, side));
      }
  return -1;
}

namespace {

/// Each node's parent from the children lists (-1 for a root). False when a node is listed as
/// a child twice, as its own child or out of range (not a forest).
bool NodeParents(const tinygltf::Model& model, const std::string& path, std::vector<int>* parent,
                 std::string* error) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  parent->assign(static_cast<size_t>(num_nodes), -1);
  for (int n = 0; n < num_nodes; ++n)
    for (int c : model.nodes[static_cast<size_t>(n)].children) {
      if (c < 0 || c >= num_nodes || c == n || (*parent)[static_cast<size_t>(c)] >= 0)
        return Fail(error,
                    path + ": node hierarchy is not a forest (node " + std::to_string(c) + ")");
      (*parent)[static_cast<size_t>(c)] = n;
    }
  return true;
}

/// Every node's global transform (glTF frame): the product of the local transforms up its
/// parent chain. False when a parent chain is longer than the number of nodes (a cycle).
bool GlobalTransforms(const tinygltf::Model& model, const std::vector<int>& parent,
                      std::vector<Eigen::Matrix4d>* global) {
  const size_t num_nodes = model.nodes.size();
  global->assign(num_nodes, Eigen::Matrix4d::Identity());
  std::vector<char> done(num_nodes, 0);
  std::vector<int> chain;  // a node and its ancestors not done yet, child first
  for (size_t start = 0; start < num_nodes; ++start) {
    chain.clear();
    for (int n = static_cast<int>(start); n >= 0 && !done[static_cast<size_t>(n)];
         n = parent[static_cast<size_t>(n)]) {
      if (chain.size() > num_nodes) return false;
      chain.push_back(n);
    }
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const size_t n = static_cast<size_t>(*it);
      const Eigen::Matrix4d local = LocalMatrix(model.nodes[n]);
      (*global)[n] = parent[n] < 0
                         ? local
                         : Eigen::Matrix4d((*global)[static_cast<size_t>(parent[n])] * local);
      done[n] = 1;
    }
  }
  return true;
}

/// The first node with both a mesh and a skin: in the default scene's depth-first order (each
/// node once), then any node; -1 if none.
int FindSkinnedMeshNode(const tinygltf::Model& model) {
  const int num_nodes = static_cast<int>(model.nodes.size());
  std::vector<int> order;
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (scene < static_cast<int>(model.scenes.size())) {
    std::vector<int> stack(model.scenes[static_cast<size_t>(scene)].nodes.rbegin(),
                           model.scenes[static_cast<size_t>(scene)].nodes.rend());
    // Each node once: a file whose children lists form a cycle (found by fuzz/gltf_template:
    // a node listed as its own child) would otherwise never end this walk.
    std::vector<char> visited(static_cast<size_t>(num_nodes), 0);
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      if (n < 0 || n >= num_nodes || visited[static_cast<size_t>(n)]) continue;
      visited[static_cast<size_t>(n)] = 1;
      order.push_back(n);
      const auto& ch = model.nodes[static_cast<size_t>(n)].children;
      stack.insert(stack.end(), ch.rbegin(), ch.rend());
    }
  }
  for (int n = 0; n < num_nodes; ++n) order.push_back(n);
  for (int n : order) {
    const tinygltf::Node& node = model.nodes[static_cast<size_t>(n)];
    if (node.mesh >= 0 && node.skin >= 0 && node.mesh < static_cast<int>(model.meshes.size()) &&
        node.skin < static_cast<int>(model.skins.size()))
      return n;
  }
  return -1;
}

/// The skin's inverse bind matrices (identity when the file has none), one per joint.
bool ReadInverseBindMatrices(const tinygltf::Model& model, const tinygltf::Skin& skin,
                             const std::string& path, std::vector<Eigen::Matrix4d>* inverse_bind,
                             std::string* error) {
  const int num_bones = static_cast<int>(skin.joints.size());
  inverse_bind->assign(static_cast<size_t>(num_bones), Eigen::Matrix4d::Identity());
  if (skin.inverseBindMatrices < 0) return true;
  std::vector<double> m;
  int count = 0;
  std::string why;
  if (!ReadGltfAccessor(model, skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4, &m, &count, &why))
    return Fail(error, path + ": inverseBindMatrices: " + why);
  if (count != num_bones)
    return Fail(error, path + ": skin has " + std::to_string(num_bones) + " joints but " +
                           std::to_string(count) + " inverse bind matrices");
  for (int b = 0; b < num_bones; ++b)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        (*inverse_bind)[static_cast<size_t>(b)](r, c) = m[static_cast<size_t>(b * 16 + c * 4 + r)];
  return true;
}

/// The skin's joints: node transforms and inverse bind matrices, indexed by bone (skin joint).
struct SkinPose {
  const tinygltf::Skin* skin = nullptr;
  const std::vector<Eigen::Matrix4d>* global = nullptr;  ///< per node
  std::vector<Eigen::Matrix4d> inverse_bind;             ///< per bone
  int num_bones() const { return static_cast<int>(skin->joints.size()); }
  /// Bone b's skinning matrix: global(joint node) * inverse_bind(b).
  Eigen::Matrix4d Skinning(int b) const {
    return (*global)[static_cast<size_t>(skin->joints[static_cast<size_t>(b)])] *
           inverse_bind[static_cast<size_t>(b)];
  }
};

/// Triangle geometry of every primitive of the skinned mesh, skinned to the file's pose (glTF
/// frame), vertices of all primitives in one list.
struct SkinGeometry {
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::vector<std::pair<int, double>>> influences;  ///< (bone, weight) per vertex
  std::vector<std::array<int, 3>> triangles;
};

/// Index of a primitive's attribute, -1 when it has none.
int Attribute(const tinygltf::Primitive& prim, const std::string& name) {
  const auto it = prim.attributes.find(name);
  return it == prim.attributes.end() ? -1 : it->second;
}

/// The (bone, weight) influences of the primitive's `nv` vertices from every JOINTS_n/WEIGHTS_n
/// pair (weights <= 0 skipped). `where` names the primitive in messages.
bool ReadInfluences(const tinygltf::Model& model, const tinygltf::Primitive& prim, int nv,
                    int num_bones, const std::string& where,
                    std::vector<std::vector<std::pair<int, double>>>* infl, std::string* error) {
  infl->assign(static_cast<size_t>(nv), {});
  std::string why;
  for (int set = 0; Attribute(prim, "JOINTS_" + std::to_string(set)) >= 0; ++set) {
    std::vector<double> jv, wv;
    int nj = 0, nw = 0;
    if (!ReadGltfAccessor(model, Attribute(prim, "JOINTS_" + std::to_string(set)),
                          TINYGLTF_TYPE_VEC4, &jv, &nj, &why) ||
        !ReadGltfAccessor(model, Attribute(prim, "WEIGHTS_" + std::to_string(set)),
                          TINYGLTF_TYPE_VEC4, &wv, &nw, &why))
      return Fail(error, where + ": JOINTS_/WEIGHTS_" + std::to_string(set) + ": " + why);
    if (nj != nv || nw != nv)
      return Fail(error, where + ": JOINTS_/WEIGHTS_" + std::to_string(set) +
                             " count differs from POSITION");
    for (int v = 0; v < nv; ++v)
      for (int k = 0; k < 4; ++k) {
        const double w = wv[static_cast<size_t>(v * 4 + k)];
        if (!(w > 0)) continue;
        if (!std::isfinite(w))
          return Fail(error, where + ": vertex " + std::to_string(v) + " has a non-finite weight");
        const double joint = jv[static_cast<size_t>(v * 4 + k)];
        if (!(joint >= 0 && joint < num_bones))
          return Fail(error, where + ": vertex " + std::to_string(v) + " names joint " +
                                 std::to_string(joint) + " of a " + std::to_string(num_bones) +
                                 "-joint skin");
        (*infl)[static_cast<size_t>(v)].emplace_back(static_cast<int>(joint), w);
      }
  }
  return true;
}

/// The primitive's triangles as indices into its `nv` vertices plus `base` (its first vertex in
/// the whole mesh); without an index accessor, consecutive vertices.
bool ReadTriangles(const tinygltf::Model& model, const tinygltf::Primitive& prim, int nv, int base,
                   const std::string& where, std::vector<std::array<int, 3>>* triangles,
                   std::string* error) {
  std::vector<double> idx;
  int ni = 0;
  std::string why;
  if (prim.indices >= 0) {
    if (!ReadGltfAccessor(model, prim.indices, TINYGLTF_TYPE_SCALAR, &idx, &ni, &why))
      return Fail(error, where + ": indices: " + why);
  } else {
    ni = nv;
    idx.resize(static_cast<size_t>(nv));
    for (int v = 0; v < nv; ++v) idx[static_cast<size_t>(v)] = v;
  }
  if (ni % 3 != 0) return Fail(error, where + ": index count is not a multiple of 3");
  for (int t = 0; t < ni / 3; ++t) {
    std::array<int, 3> tri;
    for (int k = 0; k < 3; ++k) {
      const double index = idx[static_cast<size_t>(t * 3 + k)];
      if (!(index >= 0 && index < nv))
        return Fail(error, where + ": triangle " + std::to_string(t) + " names vertex " +
                               std::to_string(index) + " of " + std::to_string(nv));
      tri[static_cast<size_t>(k)] = base + static_cast<int>(index);
    }
    triangles->push_back(tri);
  }
  return true;
}

/// Appends one triangle primitive to `geometry`: positions skinned by the normalized weights
/// (linear blend skinning), influences and triangles.
bool ReadPrimitive(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                   const SkinPose& pose, const std::string& where, SkinGeometry* geometry,
                   std::string* error) {
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
    return Fail(error, where + " is not triangles (mode " + std::to_string(prim.mode) + ")");
  if (Attribute(prim, "POSITION") < 0) return Fail(error, where + " has no POSITION");
  if (Attribute(prim, "JOINTS_0") < 0 || Attribute(prim, "WEIGHTS_0") < 0)
    return Fail(error, where + " has no JOINTS_0/WEIGHTS_0 (not skinned)");
  std::vector<double> pos;
  int nv = 0;
  std::string why;
  if (!ReadGltfAccessor(model, Attribute(prim, "POSITION"), TINYGLTF_TYPE_VEC3, &pos, &nv, &why))
    return Fail(error, where + ": POSITION: " + why);
  const int base = static_cast<int>(geometry->positions.size());
  std::vector<std::vector<std::pair<int, double>>> infl;
  if (!ReadInfluences(model, prim, nv, pose.num_bones(), where, &infl, error)) return false;
  for (int v = 0; v < nv; ++v) {
    double sum = 0;
    for (const auto& [b, w] : infl[static_cast<size_t>(v)]) sum += w;
    if (!(sum > 0))
      return Fail(error, where + ": vertex " + std::to_string(v) + " has no skinning weight");
    const Eigen::Vector4d x(pos[static_cast<size_t>(v * 3)], pos[static_cast<size_t>(v * 3 + 1)],
                            pos[static_cast<size_t>(v * 3 + 2)], 1.0);
    Eigen::Vector4d y = Eigen::Vector4d::Zero();
    for (const auto& [b, w] : infl[static_cast<size_t>(v)]) y += (w / sum) * (pose.Skinning(b) * x);
    if (!y.head<3>().allFinite() || y.head<3>().cwiseAbs().maxCoeff() > kMaxPosition)
      return Fail(error, where + ": vertex " + std::to_string(v) +
                             " is not finite or beyond +-1e6 after skinning (POSITION, node "
                             "transforms or inverseBindMatrices)");
    geometry->positions.push_back(y.head<3>());
  }
  for (auto& i : infl) geometry->influences.push_back(std::move(i));
  return ReadTriangles(model, prim, nv, base, where, &geometry->triangles, error);
}

/// Every primitive of `mesh` (ReadPrimitive). False when one is malformed or none has triangles.
bool ReadSkinGeometry(const tinygltf::Model& model, const tinygltf::Mesh& mesh,
                      const SkinPose& pose, const std::string& path, SkinGeometry* geometry,
                      std::string* error) {
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const std::string where = path + ": mesh '" + mesh.name + "' primitive " + std::to_string(pi);
    if (!ReadPrimitive(model, mesh.primitives[pi], pose, where, geometry, error)) return false;
  }
  if (geometry->positions.empty() || geometry->triangles.empty())
    return Fail(error, path + ": skinned mesh '" + mesh.name + "' has no triangles");
  return true;
}

/// How the skin's bones map to the standard joints.
struct BoneMapping {
  std::vector<std::string> bone_names;            ///< per bone (node name, or "node<N>")
  std::array<int, kNumStandardJoints> bone_of{};  ///< standard joint -> bone
  std::vector<int> fold;                          ///< bone -> standard joint it moves with
  std::vector<std::string> mapped_to;             ///< per bone, for the report
  int unmapped = 0;                               ///< bones folded into a mapped ancestor
};

/// The bones' names; true when the rig is Rigify's (it has a "spine.001").
bool NameBones(const tinygltf::Model& model, const tinygltf::Skin& skin,
               std::vector<std::string>* names) {
  bool rigify = false;
  names->assign(skin.joints.size(), "");
  for (size_t b = 0; b < skin.joints.size(); ++b) {
    const tinygltf::Node& n = model.nodes[static_cast<size_t>(skin.joints[b])];
    (*names)[b] = n.name.empty() ? "node" + std::to_string(skin.joints[b]) : n.name;
    if (SplitBoneName((*names)[b]) == std::make_pair(-1, std::string("spine001"))) rigify = true;
  }
  return rigify;
}

/// For each standard joint the bone whose name matches it best (StandardJointForBoneName's
/// priority). False naming the standard joints no bone maps to.
bool ChooseBones(const std::vector<std::string>& bone_names, bool rigify, const std::string& path,
                 const std::string& skin_name, std::array<int, kNumStandardJoints>* bone_of,
                 std::string* error) {
  std::array<int, kNumStandardJoints> best_priority;
  bone_of->fill(-1);
  best_priority.fill(1 << 30);
  for (size_t b = 0; b < bone_names.size(); ++b) {
    int prio = 0;
    const int s = StandardJointForBoneName(bone_names[b], rigify, &prio);
    if (s < 0) continue;
    if (prio < best_priority[static_cast<size_t>(s)]) {
      best_priority[static_cast<size_t>(s)] = prio;
      (*bone_of)[static_cast<size_t>(s)] = static_cast<int>(b);
    }
  }
  std::string list;
  for (int s = 0; s < kNumStandardJoints; ++s)
    if ((*bone_of)[static_cast<size_t>(s)] < 0)
      list += (list.empty() ? "" : ", ") + StandardJointName(s);
  if (list.empty()) return true;
  return Fail(error, path + ": no bone of skin '" + skin_name + "' maps to the standard joints " +
                         list +
                         " (bones are named like 'LeftForeArm', 'forearm.L' or 'left_elbow')");
}

/// The standard joint of the nearest ancestor of `node` that is mapped, -1 if none.
int NearestMappedAncestor(int node, const std::vector<int>& parent,
                          const std::vector<int>& standard_of_node) {
  for (int n = parent[static_cast<size_t>(node)]; n >= 0; n = parent[static_cast<size_t>(n)])
    if (standard_of_node[static_cast<size_t>(n)] >= 0)
      return standard_of_node[static_cast<size_t>(n)];
  return -1;
}

/// Maps the skin's bones to the standard joints: names matched (ChooseBones), the mapped bones'
/// hierarchy checked against the standard skeleton's, and every other bone folded into its
/// nearest mapped ancestor (or the pelvis).
bool MapBones(const tinygltf::Model& model, const tinygltf::Skin& skin,
              const std::vector<int>& parent, const std::string& path, BoneMapping* mapping,
              std::string* error) {
  const bool rigify = NameBones(model, skin, &mapping->bone_names);
  if (!ChooseBones(mapping->bone_names, rigify, path, skin.name, &mapping->bone_of, error))
    return false;
  const auto node_of = [&](int bone) { return skin.joints[static_cast<size_t>(bone)]; };
  std::vector<int> standard_of_node(model.nodes.size(), -1);
  for (int s = 0; s < kNumStandardJoints; ++s)
    standard_of_node[static_cast<size_t>(node_of(mapping->bone_of[static_cast<size_t>(s)]))] = s;
  for (int s = 0; s < kNumStandardJoints; ++s) {
    const int bone = mapping->bone_of[static_cast<size_t>(s)];
    const int got = NearestMappedAncestor(node_of(bone), parent, standard_of_node);
    const int expected = StandardJointParent(s);
    if (got != expected)
      return Fail(error,
                  path + ": bone '" + mapping->bone_names[static_cast<size_t>(bone)] +
                      "' (mapped to " + StandardJointName(s) + ") hangs below " +
                      (got < 0 ? std::string("no mapped bone") : StandardJointName(got)) +
                      ", expected below " +
                      (expected < 0 ? std::string("no mapped bone") : StandardJointName(expected)));
  }
  const int num_bones = static_cast<int>(skin.joints.size());
  mapping->fold.assign(static_cast<size_t>(num_bones), 0);
  mapping->mapped_to.assign(static_cast<size_t>(num_bones), "");
  for (int b = 0; b < num_bones; ++b) {
    int s = standard_of_node[static_cast<size_t>(node_of(b))];
    if (s >= 0) {
      mapping->mapped_to[static_cast<size_t>(b)] = StandardJointName(s);
    } else {
      s = NearestMappedAncestor(node_of(b), parent, standard_of_node);
      if (s < 0) s = static_cast<int>(StandardJoint::kPelvis);
      mapping->mapped_to[static_cast<size_t>(b)] = "(folded into " + StandardJointName(s) + ")";
      ++mapping->unmapped;
    }
    mapping->fold[static_cast<size_t>(b)] = s;
  }
  return true;
}

/// Welds vertices closer than `tolerance_m` (a hash grid of cells of that size; a negative
/// tolerance keeps every vertex). `remap`: vertex -> kept index; `kept`: kept index -> vertex.
void WeldVertices(const std::vector<Eigen::Vector3d>& positions, double tolerance_m,
                  std::vector<int>* remap, std::vector<int>* kept) {
  const int nv = static_cast<int>(positions.size());
  remap->assign(static_cast<size_t>(nv), 0);
  kept->clear();
  if (tolerance_m < 0) {
    for (int v = 0; v < nv; ++v) {
      (*remap)[static_cast<size_t>(v)] = v;
      kept->push_back(v);
    }
    return;
  }
  const double cell = std::max(tolerance_m, 1e-12);
  std::map<std::array<long long, 3>, std::vector<int>> grid;
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d& p = positions[static_cast<size_t>(v)];
    std::array<long long, 3> key;
    for (int c = 0; c < 3; ++c)
      key[static_cast<size_t>(c)] = static_cast<long long>(std::floor(p[c] / cell));
    int found = -1;
    for (int dx = -1; dx <= 1 && found < 0; ++dx)
      for (int dy = -1; dy <= 1 && found < 0; ++dy)
        for (int dz = -1; dz <= 1 && found < 0; ++dz) {
          const auto it = grid.find({key[0] + dx, key[1] + dy, key[2] + dz});
          if (it == grid.end()) continue;
          for (int u : it->second)
            if ((positions[static_cast<size_t>((*kept)[static_cast<size_t>(u)])] - p).norm() <=
                tolerance_m) {
              found = u;
              break;
            }
        }
    if (found < 0) {
      found = static_cast<int>(kept->size());
      kept->push_back(v);
      grid[key].push_back(found);
    }
    (*remap)[static_cast<size_t>(v)] = found;
  }
}

/// One vertex's skinning on the standard joints: its bones' weights summed per standard joint
/// (`fold`), those above `min_weight` of the total kept, at most kMaxSkinInfluences, heaviest
/// first, renormalized; its label is the heaviest joint.
void FoldWeights(const std::vector<std::pair<int, double>>& influences,
                 const std::vector<int>& fold, double min_weight, int u, SkinnedMesh* out) {
  std::array<double, kNumStandardJoints> w{};
  for (const auto& [b, wt] : influences) w[static_cast<size_t>(fold[static_cast<size_t>(b)])] += wt;
  std::vector<std::pair<double, int>> order;
  double total = 0;
  for (int s = 0; s < kNumStandardJoints; ++s) total += w[static_cast<size_t>(s)];
  for (int s = 0; s < kNumStandardJoints; ++s)
    if (w[static_cast<size_t>(s)] / total > min_weight)
      order.emplace_back(-w[static_cast<size_t>(s)], s);
  std::sort(order.begin(), order.end());
  if (order.size() > kMaxSkinInfluences) order.resize(kMaxSkinInfluences);
  double sum = 0;
  for (const auto& [nw, s] : order) sum -= nw;
  for (size_t k = 0; k < order.size(); ++k) {
    out->weight_joints(u, static_cast<Eigen::Index>(k)) = order[k].second;
    out->weights(u, static_cast<Eigen::Index>(k)) = -order[k].first / sum;
  }
  out->labels[static_cast<size_t>(u)] = order.front().second;
}

/// The template in mvcap's frame (`R`: template world from glTF): welded vertices with folded
/// weights, the triangles that welding did not collapse, and the standard skeleton at the mapped
/// bones' positions.
SkinnedMesh BuildTemplate(const SkinGeometry& geometry, const BoneMapping& mapping,
                          const SkinPose& pose, const Eigen::Matrix3d& R,
                          const GltfTemplateOptions& options) {
  std::vector<int> remap, kept;
  WeldVertices(geometry.positions, options.weld_tolerance_m, &remap, &kept);
  SkinnedMesh out;
  const int nv = static_cast<int>(kept.size());
  out.mesh.V.resize(nv, 3);
  out.labels.assign(static_cast<size_t>(nv), 0);
  out.weight_joints = Eigen::MatrixX4i::Constant(nv, 4, -1);
  out.weights = Eigen::MatrixX4d::Zero(nv, 4);
  for (int u = 0; u < nv; ++u) {
    const int v = kept[static_cast<size_t>(u)];
    out.mesh.V.row(u) = (R * geometry.positions[static_cast<size_t>(v)]).transpose();
    FoldWeights(geometry.influences[static_cast<size_t>(v)], mapping.fold, options.min_weight, u,
                &out);
  }
  std::vector<std::array<int, 3>> faces;
  for (const auto& t : geometry.triangles) {
    const std::array<int, 3> f = {remap[static_cast<size_t>(t[0])],
                                  remap[static_cast<size_t>(t[1])],
                                  remap[static_cast<size_t>(t[2])]};
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;  // collapsed by welding
    faces.push_back(f);
  }
  out.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      out.mesh.F(static_cast<Eigen::Index>(i), k) = faces[i][static_cast<size_t>(k)];
  Eigen::MatrixX3d joints(kNumStandardJoints, 3);
  for (int s = 0; s < kNumStandardJoints; ++s) {
    const int node =
        pose.skin->joints[static_cast<size_t>(mapping.bone_of[static_cast<size_t>(s)])];
    joints.row(s) =
        (R * (*pose.global)[static_cast<size_t>(node)].topRightCorner<3, 1>()).transpose();
  }
  out.skeleton = MakeStandardSkeleton(joints);
  out.Check();
  return out;
}

/// Template world from glTF, from the mapped bones' left-minus-right directions (hips and
/// shoulders) in the file's pose.
Eigen::Matrix3d TemplateWorldFromGltf(const BoneMapping& mapping, const SkinPose& pose) {
  auto joint_in_gltf = [&](StandardJoint s) -> Eigen::Vector3d {
    const int bone = mapping.bone_of[static_cast<size_t>(s)];
    const int node = pose.skin->joints[static_cast<size_t>(bone)];
    return (*pose.global)[static_cast<size_t>(node)].topRightCorner<3, 1>();
  };
  return TemplateWorldFromGltf(
      joint_in_gltf(StandardJoint::kLeftHip) - joint_in_gltf(StandardJoint::kRightHip) +
      joint_in_gltf(StandardJoint::kLeftShoulder) - joint_in_gltf(StandardJoint::kRightShoulder));
}

}  // namespace

bool ReadGltfTemplate(const std::string& path, const GltfTemplateOptions& options,
                      SkinnedMesh* skinned, std::string* error, GltfTemplateReport* report) {
  options.Check();
  if (!skinned) throw std::invalid_argument("ReadGltfTemplate: skinned is null");
  tinygltf::Model model;
  if (!LoadGltfFile(path, &model, error)) return false;
  std::vector<int> parent;
  if (!NodeParents(model, path, &parent, error)) return false;
  const int mesh_node = FindSkinnedMeshNode(model);
  if (mesh_node < 0)
    return Fail(error, path + ": no skinned mesh (no node has both a mesh and a skin)");
  const tinygltf::Node& mnode = model.nodes[static_cast<size_t>(mesh_node)];
  const tinygltf::Skin& skin = model.skins[static_cast<size_t>(mnode.skin)];
  if (skin.joints.empty()) return Fail(error, path + ": skin '" + skin.name + "' has no joints");
  for (int j : skin.joints)
    if (j < 0 || j >= static_cast<int>(model.nodes.size()))
      return Fail(error, path + ": skin joint node out of range");
  std::vector<Eigen::Matrix4d> global;
  SkinPose pose;
  pose.skin = &skin;
  pose.global = &global;
  if (!ReadInverseBindMatrices(model, skin, path, &pose.inverse_bind, error)) return false;
  if (!GlobalTransforms(model, parent, &global))
    return Fail(error, path + ": node hierarchy has a cycle");
  SkinGeometry geometry;
  if (!ReadSkinGeometry(model, model.meshes[static_cast<size_t>(mnode.mesh)], pose, path, &geometry,
                        error))
    return false;
  BoneMapping mapping;
  if (!MapBones(model, skin, parent, path, &mapping, error)) return false;
  SkinnedMesh out =
      BuildTemplate(geometry, mapping, pose, TemplateWorldFromGltf(mapping, pose), options);
  if (report) {
    report->node_name = mnode.name;
    report->gltf_vertices = static_cast<int>(geometry.positions.size());
    report->vertices = out.num_vertices();
    report->triangles = static_cast<int>(out.mesh.F.rows());
    report->bone_names = mapping.bone_names;
    report->mapped_to = mapping.mapped_to;
    report->unmapped_bones = mapping.unmapped;
    report->height_m = out.mesh.V.col(2).maxCoeff() - out.mesh.V.col(2).minCoeff();
  }
  *skinned = std::move(out);
  return true;
}

namespace {

/// JOINTS_0: the four joints of every vertex as unsigned shorts (an unused slot, -1, as 0).
int AddSkinJoints(const SkinnedMesh& skinned, GlbBuffer* buffer) {
  const size_t offset = buffer->size();
  for (int v = 0; v < skinned.num_vertices(); ++v)
    for (int k = 0; k < 4; ++k) {
      const int j = skinned.weight_joints(v, k);
      buffer->Append<uint16_t>(static_cast<uint16_t>(j < 0 ? 0 : j));
    }
  return buffer->AddAccessor(buffer->AddView(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4,
                             static_cast<size_t>(skinned.num_vertices()));
}

/// WEIGHTS_0: the four weights of every vertex as floats (an unused slot as 0).
int AddSkinWeights(const SkinnedMesh& skinned, GlbBuffer* buffer) {
  const size_t offset = buffer->size();
  for (int v = 0; v < skinned.num_vertices(); ++v)
    for (int k = 0; k < 4; ++k)
      buffer->Append<float>(
          static_cast<float>(skinned.weight_joints(v, k) < 0 ? 0.0 : skinned.weights(v, k)));
  return buffer->AddAccessor(buffer->AddView(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4,
                             static_cast<size_t>(skinned.num_vertices()));
}

/// Inverse bind matrices: translation by minus each joint's rest position (`rest`, #J x 3, world)
/// in the glTF frame (`gltf_from_world`), column major.
int AddInverseBindMatrices(const Eigen::Matrix3d& gltf_from_world, const Eigen::MatrixX3d& rest,
                           GlbBuffer* buffer) {
  const size_t offset = buffer->size();
  for (Eigen::Index j = 0; j < rest.rows(); ++j) {
    const Eigen::Vector3d p = gltf_from_world * rest.row(j).transpose();
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.topRightCorner<3, 1>() = (-p).cast<float>();
    buffer->AppendBytes(m.data(), 64);
  }
  return buffer->AddAccessor(buffer->AddView(offset, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                             TINYGLTF_TYPE_MAT4, static_cast<size_t>(rest.rows()));
}

}  // namespace

bool WriteGltfTemplate(const std::string& path, const SkinnedMesh& skinned, std::string* error) {
  skinned.Check();
  const Skeleton& sk = skinned.skeleton;
  const int nj = sk.num_joints();
  const int nv = skinned.num_vertices();
  const Eigen::Matrix3d R = WorldFromGltfMatrix().transpose();  // GltfFromWorld
  const Eigen::MatrixX3d rest = sk.RestPositions();

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "mvcap tracking/gltf_template";
  GlbBuffer buffer(&model);
  std::vector<float> xyz;
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d g = R * skinned.mesh.V.row(v).transpose();
    for (int c = 0; c < 3; ++c) xyz.push_back(static_cast<float>(g[c]));
  }
  const int pos_acc = buffer.AddFloatVec3(xyz);
  const int joints_acc = AddSkinJoints(skinned, &buffer);
  const int weights_acc = AddSkinWeights(skinned, &buffer);
  std::vector<uint32_t> indices;
  for (Eigen::Index f = 0; f < skinned.mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(skinned.mesh.F(f, k)));
  const int index_acc = buffer.AddIndices(indices);
  const int ibm_acc = AddInverseBindMatrices(R, rest, &buffer);
  buffer.Finish();

  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = pos_acc;
  prim.attributes["JOINTS_0"] = joints_acc;
  prim.attributes["WEIGHTS_0"] = weights_acc;
  prim.indices = index_acc;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "template";
  mesh.primitives.push_back(prim);
  model.meshes.push_back(mesh);

  tinygltf::Skin skin;
  skin.name = "template_skin";
  skin.inverseBindMatrices = ibm_acc;
  for (int j = 0; j < nj; ++j) {
    tinygltf::Node node;
    node.name = sk.names[static_cast<size_t>(j)];
    const Eigen::Vector3d t = R * sk.rest_offsets[static_cast<size_t>(j)];
    node.translation = {t[0], t[1], t[2]};
    model.nodes.push_back(node);
    skin.joints.push_back(j);
  }
  for (int j = 1; j < nj; ++j)
    model.nodes[static_cast<size_t>(sk.parents[static_cast<size_t>(j)])].children.push_back(j);
  skin.skeleton = 0;
  model.skins.push_back(skin);
  tinygltf::Node mesh_node;
  mesh_node.name = "template";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  model.nodes.push_back(mesh_node);
  tinygltf::Scene scene;
  scene.nodes = {0, nj};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  return WriteGlbAtomic(&model, path, error);
}

}  // namespace mvcap
