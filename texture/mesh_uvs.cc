#include "texture/mesh_uvs.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>

#include "core/glb_buffer.h"
#include "core/gltf_file.h"
#include "deform/gltf_axes.h"
#include "deform/mesh_file_check.h"
#include "deform/mesh_io.h"
#include "deform/obj_file.h"

namespace mvcap {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool Fail(std::string* error, const std::string& message) {
  *error = message;
  return false;
}

/// An atlas's texel coordinates from normalised (u, v); `v_up`: v counts from the image's
/// bottom (OBJ, PLY), otherwise from its top (glTF).
Eigen::Vector2d Texel(double u, double v, int width, int height, bool v_up) {
  return {u * width - 0.5, (v_up ? 1.0 - v : v) * height - 0.5};
}

bool ReadPlyWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                    bool* has_uvs, std::string* error) {
  Eigen::MatrixX2d uv;
  if (!ReadMeshAndVertexUvs(path, mesh, &uv, error)) return false;
  *has_uvs = uv.rows() > 0;
  if (!*has_uvs) return true;
  Atlas a;
  a.width = width, a.height = height;
  a.uv.resize(uv.rows(), 2);
  for (Eigen::Index i = 0; i < uv.rows(); ++i)
    a.uv.row(i) = Texel(uv(i, 0), uv(i, 1), width, height, /*v_up=*/true).transpose();
  a.F_uv = mesh->F;
  SetChartsFromUvConnectivity(&a);
  *atlas = std::move(a);
  return true;
}

/// Appends one triangle primitive's corners: glTF vertices welded by exact position into mesh
/// vertices (`weld`), one atlas uv per glTF vertex.
bool AppendPrimitive(const tinygltf::Model& model, const tinygltf::Primitive& prim,
                     const std::string& path, int width, int height,
                     std::map<std::array<double, 3>, int>* weld,
                     std::vector<Eigen::Vector3d>* vertices, std::vector<Eigen::Vector2d>* uvs,
                     std::vector<Eigen::Vector3i>* faces, std::vector<Eigen::Vector3i>* face_uvs,
                     std::string* error) {
  std::vector<double> pos, tex, idx;
  int nv = 0, nt = 0, ni = 0;
  std::string why;
  if (!ReadGltfAccessor(model, prim.attributes.at("POSITION"), TINYGLTF_TYPE_VEC3, &pos, &nv,
                        &why) ||
      !ReadGltfAccessor(model, prim.attributes.at("TEXCOORD_0"), TINYGLTF_TYPE_VEC2, &tex, &nt,
                        &why))
    return Fail(error, path + ": " + why);
  if (nt != nv) return Fail(error, path + ": TEXCOORD_0 and POSITION differ in count");
  if (prim.indices >= 0) {
    if (!ReadGltfAccessor(model, prim.indices, TINYGLTF_TYPE_SCALAR, &idx, &ni, &why))
      return Fail(error, path + ": " + why);
  } else {
    for (int i = 0; i < nv; ++i) idx.push_back(i);
    ni = nv;
  }
  if (ni % 3 != 0)
    return Fail(error, path + ": a triangle primitive's index count is not a multiple of 3");
  const int uv_base = uvs->size();
  std::vector<int> mesh_vertex(nv);
  for (int i = 0; i < nv; ++i) {
    const Eigen::Vector3d x =
        WorldFromGltf(Eigen::Vector3d(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]));
    if (!x.allFinite() || x.cwiseAbs().maxCoeff() > kMaxMeshCoordinate ||
        !std::isfinite(tex[2 * i]) || !std::isfinite(tex[2 * i + 1]))
      return Fail(error, path + ": vertex " + std::to_string(i) + " is not finite or beyond +-1e6");
    const auto [it, inserted] = weld->emplace(std::array<double, 3>{x.x(), x.y(), x.z()},
                                              static_cast<int>(vertices->size()));
    if (inserted) vertices->push_back(x);
    mesh_vertex[i] = it->second;
    uvs->push_back(Texel(tex[2 * i], tex[2 * i + 1], width, height, /*v_up=*/false));
  }
  for (int t = 0; t < ni; t += 3) {
    Eigen::Vector3i c;
    for (int k = 0; k < 3; ++k) {
      c[k] = static_cast<int>(idx[t + k]);
      if (c[k] < 0 || c[k] >= nv)
        return Fail(error, path + ": index " + std::to_string(c[k]) + " names no vertex");
    }
    faces->emplace_back(mesh_vertex[c[0]], mesh_vertex[c[1]], mesh_vertex[c[2]]);
    face_uvs->push_back(c + Eigen::Vector3i::Constant(uv_base));
  }
  return true;
}

bool ReadGltfWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                     std::string* error) {
  if (!std::filesystem::exists(path)) return Fail(error, path + ": no such mesh file");
  tinygltf::Model model;
  if (!LoadGltfFile(path, &model, error)) return false;
  if (model.meshes.empty()) return Fail(error, path + ": no mesh");
  std::map<std::array<double, 3>, int> weld;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector2d> uvs;
  std::vector<Eigen::Vector3i> faces, face_uvs;
  for (const tinygltf::Primitive& prim : model.meshes[0].primitives) {
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
    if (!prim.attributes.count("POSITION") || !prim.attributes.count("TEXCOORD_0")) continue;
    if (!AppendPrimitive(model, prim, path, width, height, &weld, &vertices, &uvs, &faces,
                         &face_uvs, error))
      return false;
  }
  if (faces.empty())
    return Fail(error,
                path + ": no triangle primitive with POSITION and TEXCOORD_0 in the first mesh");
  TriMesh m;
  m.V.resize(vertices.size(), 3);
  for (size_t i = 0; i < vertices.size(); ++i) m.V.row(i) = vertices[i].transpose();
  Atlas a;
  a.width = width, a.height = height;
  a.uv.resize(uvs.size(), 2);
  for (size_t i = 0; i < uvs.size(); ++i) a.uv.row(i) = uvs[i].transpose();
  m.F.resize(faces.size(), 3);
  a.F_uv.resize(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    m.F.row(f) = faces[f].transpose(), a.F_uv.row(f) = face_uvs[f].transpose();
  SetChartsFromUvConnectivity(&a);
  *mesh = std::move(m);
  *atlas = std::move(a);
  return true;
}

}  // namespace

bool ReadMeshWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                     bool* has_uvs, std::string* error) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  *has_uvs = false;
  if (ext == ".glb" || ext == ".gltf") {
    if (!ReadGltfWithUvs(path, width, height, mesh, atlas, error)) return false;
    *has_uvs = true;
    return true;
  }
  if (ext == ".ply") return ReadPlyWithUvs(path, width, height, mesh, atlas, has_uvs, error);
  if (ext == ".obj") {
    ObjPolygons probe;
    if (!ReadObjFile(path, &probe, error)) return false;
    if (!probe.texcoords.empty()) {
      *has_uvs = true;
      return ReadObjWithUvs(path, width, height, mesh, atlas, error);
    }
  }
  return ReadMesh(path, mesh, error);
}

}  // namespace mvcap
