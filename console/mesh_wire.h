#pragma once
/// Meshes sent to the page as one binary blob: uint32 #V, uint32 #F, float32 positions (#V x 3,
/// row-major, world metres), uint32 faces (#F x 3), little-endian as the machine.

#include <Eigen/Core>
#include <string>

namespace mvcap {

/// The blob of V (#V x 3) and F (#F x 3; may be empty: #F = 0).
std::string MeshToWire(const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F);

}  // namespace mvcap
