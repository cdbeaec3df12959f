#include "tracking/gltf_template.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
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
  int joint;
  std::vector<std::string> bases;  // in priority order
};

// Central joints (no side).
const std::vector<Candidates>& CentralTable(bool rigify) {
  static const std::vector<Candidates> generic = {
      {0, {"pelvis", "hips", "hip"}},
      {1, {"spine", "spine01", "abdomen", "lowerback", "spine1"}},
      {2, {"chest", "upperchest", "spine2", "spine02", "thorax", "spine1", "spine3"}},
      {3, {"neck", "neck1", "neck01"}},
      {4, {"head"}},
  };
  static const std::vector<Candidates> rig = {
      {0, {"spine", "pelvis", "hips"}},
      {1, {"spine001"}},
      {2, {"spine002", "spine003"}},
      {3, {"spine004", "neck"}},
      {4, {"spine006", "spine005", "head"}},
  };
  return rigify ? rig : generic;
}

// Sided joints: index offsets for left; right adds kRightOffset (shoulders/arms) or 4 (legs).
const std::vector<Candidates>& SidedTable() {
  static const std::vector<Candidates> table = {
      {5, {"upperarm", "arm", "shoulder"}},
      {6, {"forearm", "lowerarm", "elbow"}},
      {7, {"hand", "wrist"}},
      {11, {"thigh", "upleg", "upperleg", "hip"}},
      {12, {"shin", "leg", "lowerleg", "calf", "knee"}},
      {13, {"foot", "ankle"}},
      {14, {"toe", "toebase", "toes", "ball"}},
  };
  return table;
}

int SidedJoint(int left_joint, int side) {
  if (side == 0) return left_joint;
  return left_joint <= 7 ? left_joint + 3 : left_joint + 4;
}

// Most elements an accessor may hold (a larger count is a corrupt file, refused before the
// values are allocated).
constexpr size_t kMaxAccessorCount = 100000000;
// Largest vertex coordinate accepted after skinning (m).
constexpr double kMaxPosition = 1e6;

// Reads an accessor as doubles, `count` x `components` row-major; normalized integers are
// mapped to [0, 1] (or [-1, 1]). Returns false on a malformed accessor.
bool ReadAccessor(const tinygltf::Model& model, int index, int want_type, std::vector<double>* out,
                  int* count, std::string* why) {
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    *why = "accessor index out of range";
    return false;
  }
  const tinygltf::Accessor& acc = model.accessors[index];
  if (acc.type != want_type) {
    *why = "accessor " + std::to_string(index) + " has the wrong type";
    return false;
  }
  const int ncomp = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type));
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(acc.componentType));
  if (ncomp <= 0 || csize <= 0) {
    *why = "accessor " + std::to_string(index) + " has an unknown component type";
    return false;
  }
  if (acc.count > kMaxAccessorCount) {
    *why = "accessor " + std::to_string(index) + " count " + std::to_string(acc.count) +
           " is more than " + std::to_string(kMaxAccessorCount);
    return false;
  }
  if (acc.sparse.isSparse) {
    *why = "accessor " + std::to_string(index) + " is sparse (not supported)";
    return false;
  }
  if (acc.bufferView >= static_cast<int>(model.bufferViews.size())) {
    *why = "accessor " + std::to_string(index) + " names bufferView " +
           std::to_string(acc.bufferView) + " of " + std::to_string(model.bufferViews.size());
    return false;
  }
  if (acc.bufferView < 0) {  // all zeros
    *count = static_cast<int>(acc.count);
    out->assign(acc.count * static_cast<size_t>(ncomp), 0.0);
    return true;
  }
  const tinygltf::BufferView& view = model.bufferViews[static_cast<size_t>(acc.bufferView)];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
    *why = "bufferView " + std::to_string(acc.bufferView) + " names buffer " +
           std::to_string(view.buffer) + " of " + std::to_string(model.buffers.size());
    return false;
  }
  const tinygltf::Buffer& buffer = model.buffers[static_cast<size_t>(view.buffer)];
  const int stride = acc.ByteStride(view);
  // Every term is bounded (offsets by the buffer's size, count by kMaxAccessorCount, stride by
  // glTF's 252), so the sum cannot overflow a size_t.
  const size_t size = buffer.data.size();
  if (stride <= 0 || stride > 4096 || view.byteOffset > size || acc.byteOffset > size ||
      (acc.count > 0 && view.byteOffset + acc.byteOffset + (acc.count - 1) * static_cast<size_t>(stride) +
                                static_cast<size_t>(ncomp * csize) >
                            size)) {
    *why = "accessor " + std::to_string(index) + " runs past its buffer";
    return false;
  }
  const size_t start = view.byteOffset + acc.byteOffset;
  *count = static_cast<int>(acc.count);
  out->assign(acc.count * static_cast<size_t>(ncomp), 0.0);
  for (size_t i = 0; i < acc.count; ++i) {
    const unsigned char* p = buffer.data.data() + start + i * static_cast<size_t>(stride);
    for (int c = 0; c < ncomp; ++c) {
      const unsigned char* q = p + c * csize;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, q, 4);
          v = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_DOUBLE: {
          std::memcpy(&v, q, 8);
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          v = *q;
          if (acc.normalized) v /= 255.0;
          break;
        case TINYGLTF_COMPONENT_TYPE_BYTE:
          v = static_cast<signed char>(*q);
          if (acc.normalized) v = std::max(v / 127.0, -1.0);
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t s;
          std::memcpy(&s, q, 2);
          v = s;
          if (acc.normalized) v /= 65535.0;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          int16_t s;
          std::memcpy(&s, q, 2);
          v = s;
          if (acc.normalized) v = std::max(v / 32767.0, -1.0);
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, q, 4);
          v = u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_INT: {
          int32_t u;
          std::memcpy(&u, q, 4);
          v = u;
          break;
        }
        default:
          *why = "accessor " + std::to_string(index) + " has an unknown component type";
          return false;
      }
      (*out)[i * static_cast<size_t>(ncomp) + static_cast<size_t>(c)] = v;
    }
  }
  return true;
}

Eigen::Matrix4d LocalMatrix(const tinygltf::Node& node) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (node.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = node.matrix[static_cast<size_t>(c * 4 + r)];
    return m;
  }
  Eigen::Vector3d t = Eigen::Vector3d::Zero(), s = Eigen::Vector3d::Ones();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (node.translation.size() == 3) t << node.translation[0], node.translation[1], node.translation[2];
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
          return c.joint;
        }
    return -1;
  }
  for (const Candidates& c : SidedTable())
    for (size_t k = 0; k < c.bases.size(); ++k)
      if (c.bases[k] == base) {
        if (priority) *priority = static_cast<int>(k);
        return SidedJoint(c.joint, side);
      }
  return -1;
}

bool ReadGltfTemplate(const std::string& path, const GltfTemplateOptions& options,
                      SkinnedMesh* skinned, std::string* error, GltfTemplateReport* report) {
  options.Check();
  if (!skinned) throw std::invalid_argument("ReadGltfTemplate: skinned is null");
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (!std::filesystem::exists(path)) return Fail(error, path + ": no such file");
  bool ok = false;
  try {  // tinygltf throws on some malformed files (its JSON parser, allocations)
    ok = ext == ".gltf" ? loader.LoadASCIIFromFile(&model, &err, &warn, path)
                        : loader.LoadBinaryFromFile(&model, &err, &warn, path);
  } catch (const std::exception& e) {
    err = e.what();
    ok = false;
  }
  if (!ok) {
    std::string first = err.substr(0, err.find('\n'));
    return Fail(error, path + ": not a readable glTF 2.0 file" + (first.empty() ? "" : ": " + first));
  }
  const int num_nodes = static_cast<int>(model.nodes.size());
  // Parents from the children lists.
  std::vector<int> parent(static_cast<size_t>(num_nodes), -1);
  for (int n = 0; n < num_nodes; ++n)
    for (int c : model.nodes[static_cast<size_t>(n)].children) {
      if (c < 0 || c >= num_nodes || c == n || parent[static_cast<size_t>(c)] >= 0)
        return Fail(error, path + ": node hierarchy is not a forest (node " + std::to_string(c) +
                               ")");
      parent[static_cast<size_t>(c)] = n;
    }
  // Global transforms (glTF frame), memoized over the parent chain.
  std::vector<Eigen::Matrix4d> global(static_cast<size_t>(num_nodes));
  std::vector<char> done(static_cast<size_t>(num_nodes), 0);
  std::function<const Eigen::Matrix4d&(int, int)> Global = [&](int n, int depth) -> const Eigen::Matrix4d& {
    if (!done[static_cast<size_t>(n)]) {
      if (depth > num_nodes) throw std::runtime_error("cycle");
      const Eigen::Matrix4d local = LocalMatrix(model.nodes[static_cast<size_t>(n)]);
      global[static_cast<size_t>(n)] =
          parent[static_cast<size_t>(n)] < 0 ? local
                                             : Eigen::Matrix4d(Global(parent[static_cast<size_t>(n)], depth + 1) * local);
      done[static_cast<size_t>(n)] = 1;
    }
    return global[static_cast<size_t>(n)];
  };
  // The first skinned mesh node: scene order (depth first), then any node.
  int mesh_node = -1;
  {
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
          node.skin < static_cast<int>(model.skins.size())) {
        mesh_node = n;
        break;
      }
    }
  }
  if (mesh_node < 0)
    return Fail(error, path + ": no skinned mesh (no node has both a mesh and a skin)");
  const tinygltf::Node& mnode = model.nodes[static_cast<size_t>(mesh_node)];
  const tinygltf::Skin& skin = model.skins[static_cast<size_t>(mnode.skin)];
  const int num_bones = static_cast<int>(skin.joints.size());
  if (num_bones == 0) return Fail(error, path + ": skin '" + skin.name + "' has no joints");
  for (int j : skin.joints)
    if (j < 0 || j >= num_nodes) return Fail(error, path + ": skin joint node out of range");
  std::vector<Eigen::Matrix4d> inverse_bind(static_cast<size_t>(num_bones),
                                            Eigen::Matrix4d::Identity());
  std::string why;
  if (skin.inverseBindMatrices >= 0) {
    std::vector<double> m;
    int count = 0;
    if (!ReadAccessor(model, skin.inverseBindMatrices, TINYGLTF_TYPE_MAT4, &m, &count, &why))
      return Fail(error, path + ": inverseBindMatrices: " + why);
    if (count != num_bones)
      return Fail(error, path + ": skin has " + std::to_string(num_bones) + " joints but " +
                             std::to_string(count) + " inverse bind matrices");
    for (int b = 0; b < num_bones; ++b)
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
          inverse_bind[static_cast<size_t>(b)](r, c) = m[static_cast<size_t>(b * 16 + c * 4 + r)];
  }
  try {
    for (int n = 0; n < num_nodes; ++n) Global(n, 0);
  } catch (const std::runtime_error&) {
    return Fail(error, path + ": node hierarchy has a cycle");
  }

  // Geometry: every triangle primitive, skinned to the file's pose (glTF frame).
  std::vector<Eigen::Vector3d> positions;
  std::vector<std::vector<std::pair<int, double>>> influences;  // (bone, weight) per vertex
  std::vector<std::array<int, 3>> triangles;
  const tinygltf::Mesh& mesh = model.meshes[static_cast<size_t>(mnode.mesh)];
  for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    const tinygltf::Primitive& prim = mesh.primitives[pi];
    const std::string where = path + ": mesh '" + mesh.name + "' primitive " + std::to_string(pi);
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
      return Fail(error, where + " is not triangles (mode " + std::to_string(prim.mode) + ")");
    auto attr = [&](const std::string& name) {
      const auto it = prim.attributes.find(name);
      return it == prim.attributes.end() ? -1 : it->second;
    };
    if (attr("POSITION") < 0) return Fail(error, where + " has no POSITION");
    if (attr("JOINTS_0") < 0 || attr("WEIGHTS_0") < 0)
      return Fail(error, where + " has no JOINTS_0/WEIGHTS_0 (not skinned)");
    std::vector<double> pos;
    int nv = 0;
    if (!ReadAccessor(model, attr("POSITION"), TINYGLTF_TYPE_VEC3, &pos, &nv, &why))
      return Fail(error, where + ": POSITION: " + why);
    const int base = static_cast<int>(positions.size());
    std::vector<std::vector<std::pair<int, double>>> infl(static_cast<size_t>(nv));
    for (int set = 0; attr("JOINTS_" + std::to_string(set)) >= 0; ++set) {
      std::vector<double> jv, wv;
      int nj = 0, nw = 0;
      if (!ReadAccessor(model, attr("JOINTS_" + std::to_string(set)), TINYGLTF_TYPE_VEC4, &jv, &nj,
                        &why) ||
          !ReadAccessor(model, attr("WEIGHTS_" + std::to_string(set)), TINYGLTF_TYPE_VEC4, &wv, &nw,
                        &why))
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
          const int b = static_cast<int>(joint);
          infl[static_cast<size_t>(v)].emplace_back(b, w);
        }
    }
    for (int v = 0; v < nv; ++v) {
      double sum = 0;
      for (const auto& [b, w] : infl[static_cast<size_t>(v)]) sum += w;
      if (!(sum > 0))
        return Fail(error, where + ": vertex " + std::to_string(v) + " has no skinning weight");
      const Eigen::Vector4d x(pos[static_cast<size_t>(v * 3)], pos[static_cast<size_t>(v * 3 + 1)],
                              pos[static_cast<size_t>(v * 3 + 2)], 1.0);
      Eigen::Vector4d y = Eigen::Vector4d::Zero();
      for (const auto& [b, w] : infl[static_cast<size_t>(v)])
        y += (w / sum) * (global[static_cast<size_t>(skin.joints[static_cast<size_t>(b)])] *
                          inverse_bind[static_cast<size_t>(b)] * x);
      if (!y.head<3>().allFinite() || y.head<3>().cwiseAbs().maxCoeff() > kMaxPosition)
        return Fail(error, where + ": vertex " + std::to_string(v) +
                               " is not finite or beyond +-1e6 after skinning (POSITION, node "
                               "transforms or inverseBindMatrices)");
      positions.push_back(y.head<3>());
    }
    for (auto& i : infl) influences.push_back(std::move(i));
    std::vector<double> idx;
    int ni = 0;
    if (prim.indices >= 0) {
      if (!ReadAccessor(model, prim.indices, TINYGLTF_TYPE_SCALAR, &idx, &ni, &why))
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
        const int i = static_cast<int>(index);
        tri[static_cast<size_t>(k)] = base + i;
      }
      triangles.push_back(tri);
    }
  }
  if (positions.empty() || triangles.empty())
    return Fail(error, path + ": skinned mesh '" + mesh.name + "' has no triangles");

  // Bone names -> standard joints. Rigify's spine chain when the rig has a "spine.001".
  std::vector<std::string> bone_names(static_cast<size_t>(num_bones));
  bool rigify = false;
  for (int b = 0; b < num_bones; ++b) {
    const tinygltf::Node& n = model.nodes[static_cast<size_t>(skin.joints[static_cast<size_t>(b)])];
    bone_names[static_cast<size_t>(b)] = n.name.empty() ? "node" + std::to_string(skin.joints[static_cast<size_t>(b)]) : n.name;
    if (SplitBoneName(bone_names[static_cast<size_t>(b)]) == std::make_pair(-1, std::string("spine001")))
      rigify = true;
  }
  std::array<int, kNumStandardJoints> bone_of;  // standard joint -> bone
  std::array<int, kNumStandardJoints> best_priority;
  bone_of.fill(-1);
  best_priority.fill(1 << 30);
  for (int b = 0; b < num_bones; ++b) {
    int prio = 0;
    const int s = StandardJointForBoneName(bone_names[static_cast<size_t>(b)], rigify, &prio);
    if (s < 0) continue;
    if (prio < best_priority[static_cast<size_t>(s)]) {
      best_priority[static_cast<size_t>(s)] = prio;
      bone_of[static_cast<size_t>(s)] = b;
    }
  }
  std::vector<std::string> missing;
  for (int s = 0; s < kNumStandardJoints; ++s)
    if (bone_of[static_cast<size_t>(s)] < 0) missing.push_back(StandardJointName(s));
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    return Fail(error, path + ": no bone of skin '" + skin.name + "' maps to the standard joints " +
                           list + " (bones are named like 'LeftForeArm', 'forearm.L' or 'left_elbow')");
  }
  std::vector<int> standard_of_node(static_cast<size_t>(num_nodes), -1);
  for (int s = 0; s < kNumStandardJoints; ++s)
    standard_of_node[static_cast<size_t>(skin.joints[static_cast<size_t>(bone_of[static_cast<size_t>(s)])])] = s;
  auto nearest_mapped_ancestor = [&](int node) {
    for (int n = parent[static_cast<size_t>(node)]; n >= 0; n = parent[static_cast<size_t>(n)])
      if (standard_of_node[static_cast<size_t>(n)] >= 0) return standard_of_node[static_cast<size_t>(n)];
    return -1;
  };
  for (int s = 0; s < kNumStandardJoints; ++s) {
    const int node = skin.joints[static_cast<size_t>(bone_of[static_cast<size_t>(s)])];
    const int got = nearest_mapped_ancestor(node);
    if (got != StandardJointParent(s))
      return Fail(error, path + ": bone '" + bone_names[static_cast<size_t>(bone_of[static_cast<size_t>(s)])] + "' (mapped to " +
                             StandardJointName(s) + ") hangs below " +
                             (got < 0 ? std::string("no mapped bone") : StandardJointName(got)) +
                             ", expected below " +
                             (StandardJointParent(s) < 0 ? std::string("no mapped bone")
                                                         : StandardJointName(StandardJointParent(s))));
  }
  // Every bone's standard joint: itself, its nearest mapped ancestor, or the pelvis.
  std::vector<int> fold(static_cast<size_t>(num_bones));
  std::vector<std::string> mapped_to(static_cast<size_t>(num_bones));
  int unmapped = 0;
  for (int b = 0; b < num_bones; ++b) {
    const int node = skin.joints[static_cast<size_t>(b)];
    int s = standard_of_node[static_cast<size_t>(node)];
    if (s >= 0) {
      mapped_to[static_cast<size_t>(b)] = StandardJointName(s);
    } else {
      s = nearest_mapped_ancestor(node);
      if (s < 0) s = 0;
      mapped_to[static_cast<size_t>(b)] = "(folded into " + StandardJointName(s) + ")";
      ++unmapped;
    }
    fold[static_cast<size_t>(b)] = s;
  }

  // Weld, convert to mvcap's frame, fold weights.
  auto joint_in_gltf = [&](StandardJoint s) -> Eigen::Vector3d {
    const int node = skin.joints[static_cast<size_t>(bone_of[static_cast<size_t>(s)])];
    return global[static_cast<size_t>(node)].topRightCorner<3, 1>();
  };
  const Eigen::Matrix3d R = TemplateWorldFromGltf(
      joint_in_gltf(StandardJoint::kLeftHip) - joint_in_gltf(StandardJoint::kRightHip) +
      joint_in_gltf(StandardJoint::kLeftShoulder) - joint_in_gltf(StandardJoint::kRightShoulder));
  const int nv_in = static_cast<int>(positions.size());
  std::vector<int> remap(static_cast<size_t>(nv_in));
  std::vector<int> kept;
  if (options.weld_tolerance_m >= 0) {
    const double cell = std::max(options.weld_tolerance_m, 1e-12);
    std::map<std::array<long long, 3>, std::vector<int>> grid;
    for (int v = 0; v < nv_in; ++v) {
      const Eigen::Vector3d& p = positions[static_cast<size_t>(v)];
      std::array<long long, 3> key;
      for (int c = 0; c < 3; ++c) key[static_cast<size_t>(c)] = static_cast<long long>(std::floor(p[c] / cell));
      int found = -1;
      for (int dx = -1; dx <= 1 && found < 0; ++dx)
        for (int dy = -1; dy <= 1 && found < 0; ++dy)
          for (int dz = -1; dz <= 1 && found < 0; ++dz) {
            const auto it = grid.find({key[0] + dx, key[1] + dy, key[2] + dz});
            if (it == grid.end()) continue;
            for (int u : it->second)
              if ((positions[static_cast<size_t>(kept[static_cast<size_t>(u)])] - p).norm() <= options.weld_tolerance_m) {
                found = u;
                break;
              }
          }
      if (found < 0) {
        found = static_cast<int>(kept.size());
        kept.push_back(v);
        grid[key].push_back(found);
      }
      remap[static_cast<size_t>(v)] = found;
    }
  } else {
    for (int v = 0; v < nv_in; ++v) {
      remap[static_cast<size_t>(v)] = v;
      kept.push_back(v);
    }
  }
  SkinnedMesh out;
  const int nv = static_cast<int>(kept.size());
  out.mesh.V.resize(nv, 3);
  out.labels.assign(static_cast<size_t>(nv), 0);
  out.weight_joints = Eigen::MatrixX4i::Constant(nv, 4, -1);
  out.weights = Eigen::MatrixX4d::Zero(nv, 4);
  for (int u = 0; u < nv; ++u) {
    const int v = kept[static_cast<size_t>(u)];
    out.mesh.V.row(u) = (R * positions[static_cast<size_t>(v)]).transpose();
    std::array<double, kNumStandardJoints> w{};
    for (const auto& [b, wt] : influences[static_cast<size_t>(v)]) w[static_cast<size_t>(fold[static_cast<size_t>(b)])] += wt;
    std::vector<std::pair<double, int>> order;
    double total = 0;
    for (int s = 0; s < kNumStandardJoints; ++s) total += w[static_cast<size_t>(s)];
    for (int s = 0; s < kNumStandardJoints; ++s)
      if (w[static_cast<size_t>(s)] / total > options.min_weight) order.emplace_back(-w[static_cast<size_t>(s)], s);
    std::sort(order.begin(), order.end());
    if (order.size() > kMaxSkinInfluences) order.resize(kMaxSkinInfluences);
    double sum = 0;
    for (const auto& [nw, s] : order) sum -= nw;
    for (size_t k = 0; k < order.size(); ++k) {
      out.weight_joints(u, static_cast<Eigen::Index>(k)) = order[k].second;
      out.weights(u, static_cast<Eigen::Index>(k)) = -order[k].first / sum;
    }
    out.labels[static_cast<size_t>(u)] = order.front().second;
  }
  std::vector<std::array<int, 3>> faces;
  for (const auto& t : triangles) {
    const std::array<int, 3> f = {remap[static_cast<size_t>(t[0])], remap[static_cast<size_t>(t[1])],
                                  remap[static_cast<size_t>(t[2])]};
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;  // collapsed by welding
    faces.push_back(f);
  }
  out.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i)
    for (int k = 0; k < 3; ++k) out.mesh.F(static_cast<Eigen::Index>(i), k) = faces[i][static_cast<size_t>(k)];
  Eigen::MatrixX3d joints(kNumStandardJoints, 3);
  for (int s = 0; s < kNumStandardJoints; ++s) {
    const int node = skin.joints[static_cast<size_t>(bone_of[static_cast<size_t>(s)])];
    joints.row(s) = (R * global[static_cast<size_t>(node)].topRightCorner<3, 1>()).transpose();
  }
  out.skeleton = MakeStandardSkeleton(joints);
  out.Check();
  if (report) {
    report->node_name = mnode.name;
    report->gltf_vertices = nv_in;
    report->vertices = nv;
    report->triangles = static_cast<int>(faces.size());
    report->bone_names = bone_names;
    report->mapped_to = mapped_to;
    report->unmapped_bones = unmapped;
    report->height_m = out.mesh.V.col(2).maxCoeff() - out.mesh.V.col(2).minCoeff();
  }
  *skinned = std::move(out);
  return true;
}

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
  tinygltf::Buffer buffer;
  std::vector<unsigned char>& b = buffer.data;
  auto append = [&b](const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    b.insert(b.end(), c, c + n);
  };
  auto add_view = [&](size_t offset, int target) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offset;
    view.byteLength = b.size() - offset;
    if (target) view.target = target;
    model.bufferViews.push_back(view);
    while (b.size() % 4) b.push_back(0);
    return static_cast<int>(model.bufferViews.size()) - 1;
  };
  auto add_accessor = [&](int view, int ctype, int type, size_t count) {
    tinygltf::Accessor acc;
    acc.bufferView = view;
    acc.componentType = ctype;
    acc.type = type;
    acc.count = count;
    model.accessors.push_back(acc);
    return static_cast<int>(model.accessors.size()) - 1;
  };
  // Positions.
  size_t offset = b.size();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d g = R * skinned.mesh.V.row(v).transpose();
    for (int c = 0; c < 3; ++c) {
      const float f = static_cast<float>(g[c]);
      lo[c] = std::min(lo[c], static_cast<double>(f));
      hi[c] = std::max(hi[c], static_cast<double>(f));
      append(&f, 4);
    }
  }
  const int pos_acc = add_accessor(add_view(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                                   TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                   static_cast<size_t>(nv));
  model.accessors[static_cast<size_t>(pos_acc)].minValues = {lo[0], lo[1], lo[2]};
  model.accessors[static_cast<size_t>(pos_acc)].maxValues = {hi[0], hi[1], hi[2]};
  // Joints and weights.
  offset = b.size();
  for (int v = 0; v < nv; ++v)
    for (int k = 0; k < 4; ++k) {
      const int j = skinned.weight_joints(v, k);
      const uint16_t u = static_cast<uint16_t>(j < 0 ? 0 : j);
      append(&u, 2);
    }
  const int joints_acc = add_accessor(add_view(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                                      TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4,
                                      static_cast<size_t>(nv));
  offset = b.size();
  for (int v = 0; v < nv; ++v)
    for (int k = 0; k < 4; ++k) {
      const float f = static_cast<float>(skinned.weight_joints(v, k) < 0 ? 0.0 : skinned.weights(v, k));
      append(&f, 4);
    }
  const int weights_acc = add_accessor(add_view(offset, TINYGLTF_TARGET_ARRAY_BUFFER),
                                       TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4,
                                       static_cast<size_t>(nv));
  // Indices.
  offset = b.size();
  for (Eigen::Index f = 0; f < skinned.mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = static_cast<uint32_t>(skinned.mesh.F(f, k));
      append(&i, 4);
    }
  const int index_acc = add_accessor(add_view(offset, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                     static_cast<size_t>(skinned.mesh.F.size()));
  // Inverse bind matrices: translation by -rest position (glTF frame), column major.
  offset = b.size();
  for (int j = 0; j < nj; ++j) {
    const Eigen::Vector3d p = R * rest.row(j).transpose();
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.topRightCorner<3, 1>() = (-p).cast<float>();
    append(m.data(), 64);
  }
  const int ibm_acc = add_accessor(add_view(offset, 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                   TINYGLTF_TYPE_MAT4, static_cast<size_t>(nj));
  model.buffers.push_back(buffer);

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

  const std::string tmp = TemporaryPathFor(path);
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToFile(&model, tmp, true, true, false, true)) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return Fail(error, path + ": cannot write the glTF file");
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
