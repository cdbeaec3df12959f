#pragma once
/// A mesh file's own texture coordinates as an atlas: OBJ `vt`, PLY per-vertex texture
/// coordinates and glTF `TEXCOORD_0`.

#include <string>

#include "deform/mesh_io.h"
#include "texture/atlas.h"

namespace mvcap {

/// Reads `path` by extension with its own UVs scaled to a width x height atlas (charts by
/// SetChartsFromUvConnectivity):
/// - .obj: `vt` (ReadObjWithUvs; v flipped to rows);
/// - .ply: per-vertex `s, t`, `u, v` or `texture_u, texture_v` (float or double; v flipped to
///   rows as in OBJ) by deform/mesh_io.h's ReadMeshAndVertexUvs, so the mesh equals ReadMesh's;
/// - .glb / .gltf: the triangle primitives of the first mesh with POSITION and TEXCOORD_0
///   (glTF's v points down the image), positions through WorldFromGltf (deform/gltf_axes.h; node
///   transforms are not applied); vertices at the same position are welded into one mesh
///   vertex, so the mesh is connected across UV seams.
/// `*has_uvs` is false (and `mesh` is still read, except for glTF) when an OBJ has no `vt` or a
/// PLY no texture coordinates. Returns false with a one-line message naming the file when it
/// cannot be read, or a glTF has no triangle primitive with TEXCOORD_0.
bool ReadMeshWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                     bool* has_uvs, std::string* error);

}  // namespace mvcap
