#pragma once
/// Triangle meshes as Eigen matrices, read and written through OpenMesh (PLY, OBJ, OFF, STL).

#include <Eigen/Core>
#include <string>

namespace mvcap {

/// A triangle mesh: V is #V x 3 vertex positions (world metres unless said), F is #F x 3 vertex
/// indices, counter-clockwise seen from outside (outward normals).
struct TriMesh {
  Eigen::MatrixX3d V;
  Eigen::MatrixX3i F;
};

/// Reads a mesh by extension (.ply .obj .off .stl). Polygons are fan-triangulated. Vertex order is
/// kept as in the file. PLY and OBJ files pass CheckMeshFile first (deform/mesh_file_check.h:
/// counts that fit the file, face indices into the file's vertices, finite coordinates within
/// +-1e6). Returns false with a one-line message naming the file on failure (missing,
/// unreadable, refused by CheckMeshFile, no faces, NaN coordinates).
bool ReadMesh(const std::string& path, TriMesh* mesh, std::string* error);

/// As ReadMesh, with the per-vertex texture coordinates of a PLY (`s, t`, `u, v` or
/// `texture_u, texture_v`, as written: #V x 2) in `uv`; `uv` gets 0 rows when the file has none
/// or is not a PLY. A texture coordinate that is not finite or beyond +-1e6 is refused.
bool ReadMeshAndVertexUvs(const std::string& path, TriMesh* mesh, Eigen::MatrixX2d* uv,
                          std::string* error);

/// Writes a mesh by extension (.ply is binary little-endian) through a temporary file renamed
/// into place. Returns false with a message on failure; an existing file is left as it was.
bool WriteMesh(const std::string& path, const TriMesh& mesh, std::string* error);

}  // namespace mvcap
