#pragma once
/// Face adjacency of a triangle mesh through its edges.

#include <Eigen/Core>

namespace mvcap {

/// Faces adjacent through each edge: row f lists the face across edge (F(f,k), F(f,k+1 mod 3)),
/// -1 on a boundary (or for a non-manifold edge's third face). Works on any index array, so
/// on an atlas's F_uv it gives the adjacency within charts.
Eigen::MatrixX3i FaceAdjacency(const Eigen::MatrixX3i& F);

}  // namespace mvcap
