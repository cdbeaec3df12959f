#include "deform/scan_import.h"

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "deform/obj_file.h"

namespace mvcap {
namespace {

bool IsHelperGroup(const std::string& name) {
  return name.rfind("helper-", 0) == 0 || name.rfind("joint-", 0) == 0;
}

bool EndsWithObj(const std::string& path) {
  if (path.size() < 4) return false;
  std::string ext = path.substr(path.size() - 4);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj";
}

}  // namespace

bool ReadScanBody(const std::string& path, TriMesh* mesh, std::string* note, std::string* error) {
  if (note) note->clear();
  if (!EndsWithObj(path)) return ReadMesh(path, mesh, error);
  ObjPolygons obj;
  if (!ReadObjFile(path, &obj, error)) return false;
  std::set<std::string> helpers;
  for (const auto& g : obj.face_group)
    if (IsHelperGroup(g)) helpers.insert(g);
  if (helpers.empty()) return ReadMesh(path, mesh, error);
  std::vector<int> new_index(obj.vertices.size(), -1);
  std::vector<Eigen::Vector3i> tris;
  std::set<std::string> kept_groups;
  for (size_t f = 0; f < obj.faces.size(); ++f) {
    if (IsHelperGroup(obj.face_group[f])) continue;
    kept_groups.insert(obj.face_group[f]);
    for (int v : obj.faces[f]) new_index[v] = 0;
  }
  int n = 0;
  for (int& i : new_index)
    if (i == 0) i = n++;
  for (size_t f = 0; f < obj.faces.size(); ++f) {
    if (IsHelperGroup(obj.face_group[f])) continue;
    const auto& face = obj.faces[f];
    for (size_t k = 1; k + 1 < face.size(); ++k)
      tris.emplace_back(new_index[face[0]], new_index[face[k]], new_index[face[k + 1]]);
  }
  if (tris.empty()) {
    *error = path + ": only helper geometry (groups helper-*, joint-*)";
    return false;
  }
  TriMesh out;
  out.V.resize(n, 3);
  for (size_t v = 0; v < obj.vertices.size(); ++v)
    if (new_index[v] >= 0) out.V.row(new_index[v]) = obj.vertices[v].transpose();
  out.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t f = 0; f < tris.size(); ++f) out.F.row(f) = tris[f].transpose();
  *mesh = std::move(out);
  if (note) {
    std::string kept;
    for (const auto& g : kept_groups) kept += (kept.empty() ? "" : ", ") + g;
    *note = path + ": kept group(s) " + kept + " (" + std::to_string(n) + " of " +
            std::to_string(obj.vertices.size()) + " vertices, " + std::to_string(tris.size()) +
            " triangles); dropped " + std::to_string(helpers.size()) +
            " helper groups (helper-*, joint-*: MakeHuman's proxy and joint geometry)";
  }
  return true;
}

}  // namespace mvcap
