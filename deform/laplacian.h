#pragma once
/// Cotangent Laplacian and mesh measurements (volume, components, manifoldness) on Eigen meshes.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

namespace mvcap {

/// What the cotangent Laplacian had to clamp.
struct CotangentLaplacianStats {
  int num_degenerate_triangles = 0;  ///< zero-area triangles (their cotangents were set to 0)
  int num_clamped_angles = 0;        ///< angles whose |cot| exceeded the cap (near 0 or 180 deg)
  int num_clamped_edges = 0;         ///< edges whose summed weight was raised to the minimum
                                     ///< (non-Delaunay edges with negative cotangent sums)
};

/// The cotangent Laplacian L, #V x #V, symmetric positive semi-definite:
/// L_ij = -w_ij for every mesh edge ij, L_ii = sum_j w_ij, w_ij = (cot a_ij + cot b_ij) / 2 over
/// the one or two triangles on the edge. Robust weights: each |cot| is capped at `max_cot`, a
/// zero-area triangle contributes nothing, and every edge weight is raised to at least
/// `min_edge_weight` > 0, so L keeps the mesh's connectivity and rows sum to exactly zero
/// (L * constant = 0, so L (R v + t) = R L v for any rigid motion). F is #F x 3, V is #V x 3.
/// Throws std::invalid_argument on a face index out of range.
Eigen::SparseMatrix<double> CotangentLaplacian(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F,
                                               CotangentLaplacianStats* stats = nullptr,
                                               double max_cot = 1e3, double min_edge_weight = 1e-3);

/// Connected components through shared triangle edges/vertices: fills `labels` (#V, component
/// index, components numbered by their smallest vertex) and returns the number of components.
/// A vertex in no triangle is its own component.
int ConnectedComponents(const Eigen::MatrixX3i& F, int num_vertices, std::vector<int>* labels);

/// Checks that the mesh is usable for Laplacian deformation: every vertex in a triangle, no edge
/// shared by more than two triangles, no triangle with a repeated vertex. Returns false with a
/// one-line message naming the first offending vertex/edge/face.
bool CheckDeformableMesh(const Eigen::MatrixX3i& F, int num_vertices, std::string* error);

/// Signed enclosed volume, m^3 (divergence theorem; positive for outward normals). For an open
/// mesh this is the volume of the cone from the origin and depends on the origin.
double EnclosedVolume(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F);

/// True if every edge has exactly two triangles (a closed surface, so EnclosedVolume is exact).
bool IsClosedSurface(const Eigen::MatrixX3i& F);

/// Mean over edges of |l / l_rest - 1| (dimensionless): edge-length distortion of V vs V_rest.
double MeanEdgeLengthDistortion(const Eigen::MatrixX3d& V_rest, const Eigen::MatrixX3d& V,
                                const Eigen::MatrixX3i& F);

/// Unique undirected edges, #E x 2 with (i < j).
Eigen::MatrixX2i UniqueEdges(const Eigen::MatrixX3i& F);

}  // namespace mvcap
