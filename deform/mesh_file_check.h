#pragma once
/// Checks of a mesh file made before a reader allocates for it or hands it to OpenMesh: what
/// the file declares must fit in the file, every face index must name a vertex of the file, and
/// every coordinate must be a finite number of plausible size.

#include <cstdint>
#include <istream>
#include <string>

namespace mvcap {

/// Largest vertex or face count a mesh file may declare (a 100 million vertex scan is 2.4 GB
/// of doubles; more is a corrupt header).
constexpr int64_t kMaxMeshElements = 100000000;
/// Largest coordinate magnitude accepted, in the file's units (1000 km in metres, 1 km in mm:
/// larger is a corrupt file, and would make every later tolerance meaningless).
constexpr double kMaxMeshCoordinate = 1e6;

/// What CheckMeshFile found.
struct MeshFileFacts {
  int64_t vertices = 0;  ///< declared (PLY) or listed (OBJ) vertices
  int64_t faces = 0;     ///< declared (PLY) or listed (OBJ) faces
};

/// Checks a PLY (ascii, binary little or big endian) or OBJ file, chosen by `path`'s extension
/// (other extensions pass unchecked). PLY: the header's counts must be at most
/// kMaxMeshElements and fit in the bytes that follow the header (at least one byte per binary
/// scalar, two per ascii value), then every vertex's x, y, z and every face's vertex indices are
/// read and checked. OBJ: every `v` line's coordinates and every `f` line's vertex indices
/// (1-based, negative = relative; `v/vt/vn` corners). Refused: a coordinate that is not finite
/// or beyond kMaxMeshCoordinate, a face index outside the file's vertices, a file that ends
/// early. Returns false with one line naming the file, the element (vertex k, face k), and for
/// OBJ and ascii PLY the line.
bool CheckMeshFile(const std::string& path, MeshFileFacts* facts, std::string* error);

/// As CheckMeshFile on a stream; `extension` is ".ply" or ".obj" (lower case) and `path` only
/// names the file in messages; `size_bytes` is the stream's length.
bool CheckMeshStream(std::istream& in, int64_t size_bytes, const std::string& extension,
                     const std::string& path, MeshFileFacts* facts, std::string* error);

}  // namespace mvcap
