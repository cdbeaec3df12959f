#pragma once
/// The largest connected component of a mesh (helper geometry such as MakeHuman's proxies and
/// joint markers dropped from a scan).

#include "deform/mesh_io.h"

namespace mvcap {

/// The component of `mesh` with the most vertices (the first such in vertex order on a tie),
/// its vertices renumbered in their original order and its faces kept in their original order.
/// *num_components (may be null) gets the mesh's component count. A mesh without vertices comes
/// back empty.
TriMesh LargestComponent(const TriMesh& mesh, int* num_components);

}  // namespace mvcap
