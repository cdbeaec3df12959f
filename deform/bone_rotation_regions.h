#pragma once
/// Rotation regions of a scan driven by a skeleton (GuidedDeformation::Options::
/// rotation_regions): the vertices around the middle of each marked bone, which then turn
/// rigidly with that bone's markers, so the harmonic blend of rotations between markers stays
/// at the joints, as in linear-blend skinning.

#include <Eigen/Core>
#include <vector>

namespace mvcap {

struct BoneRotationRegionOptions {
  /// A vertex joins a bone's region when its closest point on the bone lies in this part of
  /// the bone (fractions of its length from the bone's start joint).
  double start_fraction = 0.2, end_fraction = 0.8;
  double min_bone_m = 0.1;  ///< shorter bones (fingers, toes, a neck) get no region
  /// The vertex's next closest bone of another joint must be at least this much farther than
  /// its closest (an inner thigh beside the other thigh, a hand beside a hip stay free).
  double ambiguity_ratio = 1.5;
  /// Throws std::invalid_argument unless 0 <= start_fraction < end_fraction <= 1, min_bone_m
  /// >= 0 and ambiguity_ratio >= 1.
  void Check() const;
};

/// Per scan vertex the marker whose rotation it takes, or -1. scan_V: #V x 3 rest pose; joints:
/// #J x 3 rest joint positions and parents (#J, -1 for the root), in the scan's frame (world
/// metres); marker_joints: per marker the joint its template vertex rides with (the bone's
/// start joint: BoneTemplate's labels) and marker_positions (K x 3) the template markers at
/// rest. Bones are the segments from a joint to each child; a joint rides with its own
/// rotation, so every bone leaving a joint belongs to that joint. A vertex is given the marker
/// of its closest bone's joint nearest to it when that bone is at least min_bone_m long, has a
/// marker, the vertex's closest point on it lies between start_fraction and end_fraction of
/// its length, and every bone of another joint is ambiguity_ratio farther. Throws
/// std::invalid_argument on size mismatches or joint indices out of range.
std::vector<int> BoneRotationRegions(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3d& joints,
                                     const std::vector<int>& parents,
                                     const std::vector<int>& marker_joints,
                                     const Eigen::MatrixX3d& marker_positions,
                                     const BoneRotationRegionOptions& options = {});

}  // namespace mvcap
