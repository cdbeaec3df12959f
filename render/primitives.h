#pragma once
/// Simple closed meshes for tests, benchmarks and stand-in objects.

#include <Eigen/Core>
#include <cstdint>

#include "deform/mesh_io.h"

namespace mvcap {

/// Axis-aligned box centred at the origin with edge lengths `size_m` (metres). Each face is an
/// n x n grid of quads (n = subdivisions >= 1), two triangles each: 12 n^2 faces, welded
/// vertices, counter-clockwise seen from outside. Throws std::invalid_argument on n < 1.
TriMesh MakeBoxMesh(const Eigen::Vector3d& size_m, int subdivisions);

/// Latitude-longitude ellipsoid centred at the origin with semi-axes `radii_m` (x, y, z).
/// `rings` >= 2 latitude bands between the poles (+z first), `segments` >= 3 longitudes:
/// 2 + (rings - 1) * segments vertices, 2 * segments * (rings - 1) faces, counter-clockwise
/// seen from outside. With relief > 0 each non-pole vertex's radius is scaled by
/// 1 + relief * (2 u - 1), u in [0, 1) hashed from (seed, vertex index): a noisy, still
/// star-shaped surface. Throws std::invalid_argument on bad counts or relief outside [0, 1).
TriMesh MakeEllipsoidMesh(const Eigen::Vector3d& radii_m, int rings, int segments,
                          double relief = 0.0, uint64_t seed = 1);

}  // namespace mvcap
