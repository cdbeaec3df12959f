// OpenMesh's PropertyT<Vec3d>::push_back copies a default (uninitialized by design) vector
// (GCC's warning; clang has no -Wmaybe-uninitialized).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include "deform/mesh_io.h"

#include <unistd.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "deform/mesh_file_check.h"

namespace mvcap {
namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
  typedef OpenMesh::Vec2d TexCoord2D;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;

std::string Extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

/// The PLY file's bytes with the header's `texture_u` / `texture_v` vertex properties renamed to
/// `u` / `v`, the names OpenMesh's reader knows (the body is unchanged).
bool PlyWithKnownUvNames(const std::string& path, std::string* bytes, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open mesh file";
    return false;
  }
  std::ostringstream all;
  all << in.rdbuf();
  *bytes = all.str();
  const size_t end = bytes->find("end_header");
  if (end == std::string::npos) {
    *error = path + ": no PLY header end";
    return false;
  }
  std::string header = bytes->substr(0, end);
  for (const auto& [from, to] : {std::pair<std::string, std::string>{" texture_u\n", " u\n"},
                                 {" texture_v\n", " v\n"},
                                 {" texture_u\r\n", " u\r\n"},
                                 {" texture_v\r\n", " v\r\n"}})
    for (size_t at = header.find(from); at != std::string::npos;
         at = header.find(from, at + to.size()))
      header.replace(at, from.size(), to);
  *bytes = header + bytes->substr(end);
  return true;
}

/// Reads `path` into `pm`, with the PLY's per-vertex texture coordinates when `uv` is asked.
bool ReadPolyMesh(const std::string& path, bool uv, PolyMesh* pm, bool* has_uv,
                  std::string* error) {
  OpenMesh::IO::Options opt;
  bool ok = false;
  if (uv && Extension(path) == ".ply") {
    std::string bytes;
    if (!PlyWithKnownUvNames(path, &bytes, error)) return false;
    pm->request_vertex_texcoords2D();
    opt = OpenMesh::IO::Options::VertexTexCoord;
    std::istringstream stream(bytes);
    ok = OpenMesh::IO::read_mesh(*pm, stream, ".ply", opt);
  } else {
    ok = OpenMesh::IO::read_mesh(*pm, path, opt);
  }
  if (!ok) {
    *error = path + ": cannot read mesh (unsupported or corrupt file)";
    return false;
  }
  *has_uv = uv && opt.vertex_has_texcoord();
  return true;
}

}  // namespace

bool ReadMesh(const std::string& path, TriMesh* mesh, std::string* error) {
  return ReadMeshAndVertexUvs(path, mesh, nullptr, error);
}

bool ReadMeshAndVertexUvs(const std::string& path, TriMesh* mesh, Eigen::MatrixX2d* uv,
                          std::string* error) {
  if (!std::filesystem::exists(path)) {
    *error = path + ": no such mesh file";
    return false;
  }
  MeshFileFacts facts;
  if (!CheckMeshFile(path, &facts, error)) return false;
  PolyMesh pm;
  bool has_uv = false;
  if (!ReadPolyMesh(path, uv != nullptr, &pm, &has_uv, error)) return false;
  if (pm.n_faces() == 0) {
    *error = path + ": mesh has no faces";
    return false;
  }
  mesh->V.resize(static_cast<Eigen::Index>(pm.n_vertices()), 3);
  if (uv) uv->resize(has_uv ? static_cast<Eigen::Index>(pm.n_vertices()) : 0, 2);
  for (const auto vh : pm.vertices()) {
    const auto& p = pm.point(vh);
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(p[k])) {
        *error = path + ": vertex " + std::to_string(vh.idx()) + " has a non-finite coordinate";
        return false;
      }
      mesh->V(vh.idx(), k) = p[k];
    }
    if (!has_uv) continue;
    const auto& t = pm.texcoord2D(vh);
    if (!std::isfinite(t[0]) || !std::isfinite(t[1]) || std::abs(t[0]) > kMaxMeshCoordinate ||
        std::abs(t[1]) > kMaxMeshCoordinate) {
      *error = path + ": vertex " + std::to_string(vh.idx()) +
               ": texture coordinate is not a finite number within +-1e6";
      return false;
    }
    uv->row(vh.idx()) << t[0], t[1];
  }
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(pm.n_faces() * 2);
  for (const auto fh : pm.faces()) {
    std::vector<int> idx;
    for (const auto vh : pm.fv_range(fh)) idx.push_back(vh.idx());
    for (size_t k = 1; k + 1 < idx.size(); ++k) tris.emplace_back(idx[0], idx[k], idx[k + 1]);
  }
  mesh->F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i)
    mesh->F.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  return true;
}

bool WriteMesh(const std::string& path, const TriMesh& mesh, std::string* error) {
  PolyMesh pm;
  std::vector<PolyMesh::VertexHandle> vh(mesh.V.rows());
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    vh[i] = pm.add_vertex(PolyMesh::Point(mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2)));
  int skipped = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= mesh.V.rows())
        throw std::invalid_argument("WriteMesh: face index out of range");
    const auto fh = pm.add_face(vh[mesh.F(f, 0)], vh[mesh.F(f, 1)], vh[mesh.F(f, 2)]);
    if (!fh.is_valid()) ++skipped;
  }
  if (skipped > 0) {
    // OpenMesh refuses non-manifold faces; a PLY written without them would silently differ.
    *error = path + ": " + std::to_string(skipped) + " non-manifold faces cannot be written";
    return false;
  }
  const std::string ext = Extension(path);
  const std::string tmp = TemporaryPathKeepingExtension(path);
  OpenMesh::IO::Options opt;
  if (ext == ".ply") opt += OpenMesh::IO::Options::Binary;
  if (!OpenMesh::IO::write_mesh(pm, tmp, opt, 10)) {
    DiscardTemporary(tmp);
    *error = path + ": cannot write mesh";
    return false;
  }
  return RenameIntoPlace(tmp, path, error);
}

}  // namespace mvcap
