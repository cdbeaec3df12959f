#include "deform/scan_import.h"

#include "deform/mesh_file_check.h"

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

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

struct ObjFile {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<int>> faces;  // 0-based
  std::vector<std::string> face_group;
};

bool ParseObj(const std::string& path, ObjFile* obj, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  std::string line, group = "default";
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ss(line);
    std::string tag;
    ss >> tag;
    if (tag == "v") {
      Eigen::Vector3d v;
      if (!(ss >> v.x() >> v.y() >> v.z()) || !v.allFinite()) {
        *error = path + ":" + std::to_string(line_no) + ": bad vertex";
        return false;
      }
      obj->vertices.push_back(v);
    } else if (tag == "g") {
      ss >> group;
    } else if (tag == "f") {
      std::vector<int> face;
      std::string item;
      while (ss >> item) {
        const int raw = std::atoi(item.c_str());
        const int index = raw < 0 ? static_cast<int>(obj->vertices.size()) + raw : raw - 1;
        if (raw == 0 || index < 0) {
          *error = path + ":" + std::to_string(line_no) + ": bad face index '" + item + "'";
          return false;
        }
        face.push_back(index);
      }
      if (face.size() < 3) {
        *error = path + ":" + std::to_string(line_no) + ": face with fewer than 3 vertices";
        return false;
      }
      obj->faces.push_back(std::move(face));
      obj->face_group.push_back(group);
    }
  }
  for (const auto& f : obj->faces)
    for (int v : f)
      if (v >= static_cast<int>(obj->vertices.size())) {
        *error = path + ": face index " + std::to_string(v + 1) + " beyond the " +
                 std::to_string(obj->vertices.size()) + " vertices";
        return false;
      }
  return true;
}

}  // namespace

bool ReadScanBody(const std::string& path, TriMesh* mesh, std::string* note, std::string* error) {
  if (note) note->clear();
  if (!EndsWithObj(path)) return ReadMesh(path, mesh, error);
  MeshFileFacts facts;  // indices and coordinates checked before ParseObj converts them
  if (!CheckMeshFile(path, &facts, error)) return false;
  ObjFile obj;
  if (!ParseObj(path, &obj, error)) return false;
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
