#include "deform/obj_file.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace mvcap {
namespace {

std::string ObjNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

bool ReadObjStream(std::istream& in, const std::string& path, ObjPolygons* obj,
                   MeshFileFacts* facts, std::string* error) {
  std::string line, group = "default";
  int line_no = 0;
  int64_t vertices = 0, faces = 0;
  long long max_index = -1;  // the largest absolute face index (0-based), its line and face
  int max_index_line = 0;
  int64_t max_index_face = 0;
  int64_t texcoords = 0;
  long long max_texcoord = -1;  // the same for texture coordinate indices
  int max_texcoord_line = 0;
  int64_t max_texcoord_face = 0;
  const auto fail = [&](const std::string& what) {
    *error = path + ":" + std::to_string(line_no) + ": " + what;
    return false;
  };
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ss(line);
    std::string tag;
    ss >> tag;
    if (tag == "v") {
      double c[3];
      for (int k = 0; k < 3; ++k) {
        std::string token;
        char* end = nullptr;
        if (!(ss >> token) ||
            (c[k] = std::strtod(token.c_str(), &end), end != token.c_str() + token.size()))
          return fail("vertex " + std::to_string(vertices) + ": needs 3 numbers");
        if (!std::isfinite(c[k]))
          return fail("vertex " + std::to_string(vertices) + ": coordinate " + "xyz"[k] +
                      " is not a finite number");
        if (std::abs(c[k]) > kMaxMeshCoordinate)
          return fail("vertex " + std::to_string(vertices) + ": coordinate " + "xyz"[k] + " = " +
                      ObjNumber(c[k]) + " is beyond +-1e6 (corrupt file?)");
      }
      if (++vertices > kMaxMeshElements)
        return fail("more than " + std::to_string(kMaxMeshElements) + " vertices");
      if (obj) obj->vertices.emplace_back(c[0], c[1], c[2]);
    } else if (tag == "vt") {
      double t[2];
      for (int k = 0; k < 2; ++k) {
        std::string token;
        char* end = nullptr;
        if (!(ss >> token) ||
            (t[k] = std::strtod(token.c_str(), &end), end != token.c_str() + token.size()) ||
            !std::isfinite(t[k]) || std::abs(t[k]) > kMaxMeshCoordinate)
          return fail("texture coordinate " + std::to_string(texcoords) +
                      " needs 2 finite numbers within +-1e6");
      }
      if (++texcoords > kMaxMeshElements)
        return fail("more than " + std::to_string(kMaxMeshElements) + " texture coordinates");
      if (obj) obj->texcoords.emplace_back(t[0], t[1]);
    } else if (tag == "g") {
      ss >> group;
    } else if (tag == "f") {
      std::string corner;
      std::vector<int> face, face_texcoords;
      while (ss >> corner) {
        char* end = nullptr;
        const long long raw = std::strtoll(corner.c_str(), &end, 10);
        if (end == corner.c_str() || (*end != '\0' && *end != '/'))
          return fail("face " + std::to_string(faces) + ": bad vertex index '" +
                      corner.substr(0, 40) + "'");
        // Relative (negative) indices count back from the vertices read so far; absolute ones
        // may name a vertex listed later in the file and are checked at the end.
        const long long index = raw < 0 ? vertices + raw : raw - 1;
        if (raw == 0 || index < 0 || (raw < 0 && index >= vertices))
          return fail("face " + std::to_string(faces) + " refers to vertex " +
                      corner.substr(0, 40) + " but " + std::to_string(vertices) +
                      " vertices precede it");
        if (index > max_index) max_index = index, max_index_line = line_no, max_index_face = faces;
        face.push_back(static_cast<int>(std::min<long long>(index, kMaxMeshElements)));
        // The corner's texture coordinate: v/vt or v/vt/vn (v//vn and v have none).
        int texcoord = -1;
        if (*end == '/' && end[1] != '/' && end[1] != '\0') {
          const char* start = end + 1;
          char* tend = nullptr;
          const long long traw = std::strtoll(start, &tend, 10);
          const long long tindex = traw < 0 ? texcoords + traw : traw - 1;
          if (tend == start || (*tend != '\0' && *tend != '/') || traw == 0 || tindex < 0 ||
              (traw < 0 && tindex >= texcoords) || traw > kMaxMeshElements)
            return fail("bad texture coordinate index in '" + corner.substr(0, 40) + "'");
          if (tindex > max_texcoord)
            max_texcoord = tindex, max_texcoord_line = line_no, max_texcoord_face = faces;
          texcoord = static_cast<int>(tindex);
        }
        if (obj && (texcoord >= 0 || !face_texcoords.empty())) {
          face_texcoords.resize(face.size() - 1, -1);
          face_texcoords.push_back(texcoord);
        }
      }
      if (face.size() < 3)
        return fail("face " + std::to_string(faces) + " has fewer than 3 vertices");
      ++faces;
      if (obj) {
        if (!face_texcoords.empty()) face_texcoords.resize(face.size(), -1);
        obj->faces.push_back(std::move(face));
        obj->face_group.push_back(group);
        obj->face_texcoords.push_back(std::move(face_texcoords));
        face_texcoords.clear();
      }
    }
  }
  if (max_index >= vertices) {
    line_no = max_index_line;
    return fail("face " + std::to_string(max_index_face) + " refers to vertex " +
                std::to_string(max_index + 1) + " but the file has " + std::to_string(vertices) +
                " vertices (1.." + std::to_string(vertices) + ")");
  }
  if (max_texcoord >= texcoords) {
    line_no = max_texcoord_line;
    return fail("face " + std::to_string(max_texcoord_face) + " refers to texture coordinate " +
                std::to_string(max_texcoord + 1) + " but the file has " +
                std::to_string(texcoords));
  }
  facts->vertices = vertices;
  facts->faces = faces;
  return true;
}

bool ReadObjFile(const std::string& path, ObjPolygons* obj, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open mesh file";
    return false;
  }
  MeshFileFacts facts;
  return ReadObjStream(in, path, obj, &facts, error);
}

}  // namespace mvcap
