#pragma once
/// The one OBJ reader of the product libraries: vertices (`v`), texture coordinates (`vt`),
/// polygon faces (`f`, 1-based, negative = relative, `v/vt/vn` corners) and the group (`g`)
/// each face is in, checked as
/// CheckMeshFile checks an OBJ (deform/mesh_file_check.h) while it is read.

#include <Eigen/Core>
#include <istream>
#include <string>
#include <vector>

#include "deform/mesh_file_check.h"

namespace mvcap {

/// An OBJ file's polygons, in file order and the file's units and frame.
struct ObjPolygons {
  std::vector<Eigen::Vector3d> vertices;   ///< every `v` line
  std::vector<std::vector<int>> faces;     ///< 0-based vertex indices, 3 or more per face
  std::vector<std::string> face_group;     ///< per face: the first name of the last `g` line
                                           ///< before it ("default" before any)
  std::vector<Eigen::Vector2d> texcoords;  ///< every `vt` line (u, v as written)
  /// Per face: 0-based texcoord index per corner (-1 for a corner without one), or empty when
  /// no corner of the face has one.
  std::vector<std::vector<int>> face_texcoords;
};

/// Reads an OBJ stream; `path` only names the file in messages. Refused, with one line naming
/// the file, the line and the element (vertex k, face k): a vertex without 3 numbers, a
/// coordinate that is not finite or beyond kMaxMeshCoordinate, more than kMaxMeshElements
/// vertices, a face with fewer than 3 corners or a corner index that names no vertex of the
/// file (a relative one counts back from the vertices read so far; an absolute one may name a
/// later vertex), a `vt` without 2 finite numbers within +-1e6, a corner's texture coordinate
/// index that is not a number or names no `vt` of the file (the same rules). Other lines (`vn`,
/// `usemtl`, ...) are passed over. `obj` may be null to
/// check and count only; `facts` gets the vertex and face counts.
bool ReadObjStream(std::istream& in, const std::string& path, ObjPolygons* obj,
                   MeshFileFacts* facts, std::string* error);

/// As ReadObjStream on the file `path` ("PATH: cannot open mesh file" when it cannot be opened).
bool ReadObjFile(const std::string& path, ObjPolygons* obj, std::string* error);

}  // namespace mvcap
