#pragma once

#include <Eigen/Core>

namespace mvcap {

/// The one axis convention of every glTF file mvcap writes or reads (docs/conventions.md):
/// mvcap's world (z up, metres) maps to glTF's y-up frame as (x, y, z) -> (x, z, -y), a proper
/// rotation of -90 degrees about x. Blender's glTF importer applies the inverse
/// ((x, y, z)_gltf -> (x, -z, y)), so an imported file lands exactly in mvcap's world and lines up
/// with the rig's cameras. Directions (normals, axes) map the same way; lengths are unchanged.
inline Eigen::Vector3d GltfFromWorld(const Eigen::Vector3d& x_in_world) {
  return {x_in_world.x(), x_in_world.z(), -x_in_world.y()};
}

/// Inverse of `GltfFromWorld`: a point or direction of a glTF file's y-up frame in mvcap's world.
inline Eigen::Vector3d WorldFromGltf(const Eigen::Vector3d& x_in_gltf) {
  return {x_in_gltf.x(), -x_in_gltf.z(), x_in_gltf.y()};
}

}  // namespace mvcap
