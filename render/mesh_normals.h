#pragma once
/// Per-vertex normals of a triangle mesh, for shading.

#include <Eigen/Core>

namespace mvcap {

/// Area-weighted vertex normals: N is #V x 3 unit vectors, the normalized sum of the (unnormalized,
/// area-proportional) normals of the faces around each vertex. Faces are counter-clockwise seen
/// from outside (deform/mesh_io.h), so normals point outwards. A vertex used by no face, or whose
/// face normals cancel, gets (0, 0, 0). Throws std::invalid_argument on an index out of range.
Eigen::MatrixX3d ComputeVertexNormals(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F);

}  // namespace mvcap
