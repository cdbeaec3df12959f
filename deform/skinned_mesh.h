#pragma once
/// Skinned meshes: a triangle mesh riding on a kinematic skeleton by linear blend skinning,
/// with a per-vertex body-segment label (docs/conventions.md, "Skeletons and joints").

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/mesh_io.h"
#include "deform/skeleton.h"

namespace mvcap {

/// Most joints influencing one vertex.
constexpr int kMaxSkinInfluences = 4;

/// A mesh, its skeleton (rest pose = the pose the mesh is modelled in) and skinning data.
/// Weights are compact: row i of weight_joints / weights lists up to 4 (joint, weight) pairs of
/// vertex i; unused slots have joint -1 and weight 0. Used weights are > 0 and sum to 1.
struct SkinnedMesh {
  TriMesh mesh;                    ///< rest-pose surface, world metres
  Skeleton skeleton;               ///< rest skeleton in the same frame
  std::vector<int> labels;         ///< #V: the joint whose segment the vertex belongs to (the
                                   ///< `left_elbow` segment is the forearm)
  Eigen::MatrixX4i weight_joints;  ///< #V x 4 joint indices, -1 for an unused slot
  Eigen::MatrixX4d weights;        ///< #V x 4 weights, 0 for an unused slot

  int num_vertices() const { return static_cast<int>(mesh.V.rows()); }
  /// Throws std::invalid_argument naming the first broken invariant: sizes, joint or label
  /// indices out of range, negative weights, weights not summing to 1 within 1e-9.
  void Check() const;
};

/// Linear blend skinning: x_i' = sum_k w_ik * (SkinningTransforms[j_ik] * x_i), world #V x 3.
/// Computed as x_i + sum_k w_ik (T_k x_i - x_i), so the rest pose returns the rest vertices
/// bit-for-bit and a vertex with one influence moves exactly rigidly. Throws
/// std::invalid_argument if the pose has the wrong number of joints.
Eigen::MatrixX3d SkinVertices(const SkinnedMesh& skinned, const Pose& pose);

/// Writes the mesh as PLY (deform/mesh_io.h, binary) and a JSON sidecar with the skeleton
/// (names, parent names, rest offsets and rest positions in metres), labels and weights:
///   {"format": "mvcap-skinned-mesh", "version": 1, "mesh": "<ply file name>",
///    "vertex_count": N,
///    "joints": [{"name": "pelvis", "parent": null, "rest_offset": [x, y, z],
///                "rest_position": [x, y, z]}, ...],
///    "labels": [j0, j1, ...],                     // joint index per vertex
///    "weights": [[[j, w], [j, w]], ...]}          // up to 4 (joint index, weight) per vertex
/// The PLY holds the vertices as 32-bit floats (OpenMesh's PLY writer in deform/mesh_io), so a
/// read-back mesh is the written one rounded to float (relative error <= 2^-24, about 0.1 um
/// at 2 m); the JSON numbers round-trip exactly. Both files go through temporary names renamed
/// into place. Returns false with one line naming
/// the file on failure. Throws std::invalid_argument if `skinned` breaks its invariants.
bool WriteSkinnedMesh(const std::string& ply_path, const std::string& json_path,
                      const SkinnedMesh& skinned, std::string* error);

/// Reads what WriteSkinnedMesh wrote. Returns false with one line naming the file and the
/// problem (unreadable, vertex count mismatch between PLY and JSON, a parent or weight naming a
/// missing joint, weights not summing to 1 within 1e-6, ...). On failure `skinned` is unchanged.
bool ReadSkinnedMesh(const std::string& ply_path, const std::string& json_path,
                     SkinnedMesh* skinned, std::string* error);

}  // namespace mvcap
