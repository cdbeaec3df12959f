#pragma once
/// Reading a body scan for animation: MakeHuman-style OBJ helper geometry (groups named
/// `helper-*` and `joint-*`: proxies for clothes, eyes and joint markers) is dropped.

#include <string>

#include "deform/mesh_io.h"

namespace mvcap {

/// Reads a mesh like ReadMesh; an OBJ with groups (`g name`) whose names start with `helper-`
/// or `joint-` keeps only the faces of the other groups and the vertices they use (renumbered
/// in file order; polygons fan-triangulated). *note (may be null) gets one log line saying what
/// was dropped, or stays empty. Returns false with one line naming the file on failure.
bool ReadScanBody(const std::string& path, TriMesh* mesh, std::string* note, std::string* error);

}  // namespace mvcap
