#pragma once
/// BVH (Biovision hierarchy) motion files, and the bone skeleton as a moving template mesh
/// (de Aguiar et al. 2007, Sect. 4.1: "transforming the actual bone skeleton into a triangle
/// mesh").

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace mvcap {

/// A BVH file as read: joints in file order (parents first), raw channel values per frame.
struct BvhMotion {
  struct Joint {
    std::string name;
    int parent = -1;
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< file units, file axes
    /// Channel kinds in file order: 0-2 = X/Y/Z position, 3-5 = X/Y/Z rotation (degrees).
    std::vector<int> channels;
    int first_channel = 0;  ///< column of its first channel in `values`
    bool end_site = false;  ///< an "End Site" (no channels)
  };
  std::vector<Joint> joints;
  Eigen::MatrixXd values;  ///< frames x channels
  double frame_time_s = 0.0;

  int num_frames() const { return static_cast<int>(values.rows()); }
  /// World transforms of every joint for a frame, file units and axes:
  /// world_from_joint = world_from_parent * T(offset [+ position channels]) * R(rotation
  /// channels in file order). Throws std::invalid_argument on a frame out of range.
  std::vector<Eigen::Isometry3d> WorldFromJoint(int frame) const;
};

/// Reads a BVH file (HIERARCHY with ROOT/JOINT/End Site, OFFSET, CHANNELS; MOTION with Frames,
/// Frame Time and one row of channel values per frame). Returns false with one line naming the
/// file and the line number on a syntax error, a channel-count mismatch, missing frames, or a
/// frame count over 1e7 or more than the rest of the file can hold (checked before allocating).
bool ReadBvh(const std::string& path, BvhMotion* motion, std::string* error);

struct BoneTemplateOptions {
  /// Maps file coordinates to world metres: x_world = world_from_file * (scale * x_file).
  /// Default: BVH's y-up, character facing +z, to mvcap's z-up facing +y (x_w = -x, y_w = z,
  /// z_w = y), with CMU's unit (inches * 1/0.45) to metres.
  double scale = 0.0254 / 0.45;
  Eigen::Matrix3d world_from_file = (Eigen::Matrix3d() << -1, 0, 0, 0, 0, 1, 0, 1, 0).finished();
  int sides = 6;           ///< prism sides per bone
  double radius_m = 0.02;  ///< bone solid radius (capped at 20% of the bone length)
  /// A third ring of vertices half-way along each bone (for markers at mid-bone,
  /// DefaultMarkerOptions::mid_bone_rings).
  bool middle_ring = false;
  /// Throws std::invalid_argument if sides < 3, radius or scale not positive, or the matrix is
  /// not a rotation.
  void Check() const;
};

/// The bone skeleton as a moving mesh: one closed triangulated prism per bone (joint with a
/// parent and a non-zero offset; rings of `sides` vertices at both ends, and half-way with
/// middle_ring, and a centre on each cap), riding rigidly with its parent joint.
/// `reference_frame`'s pose is the rest pose of the returned mesh. Outputs: V_rest (#V x 3 world
/// m), F (#F x 3), per-vertex segment label (the joint the bone rides with, i.e. its parent joint,
/// index into motion.joints, as docs/conventions.md names segments), and frames[i]
/// (#V x 3) for each requested frame index. Throws std::invalid_argument on a frame out of
/// range.
void BoneTemplate(const BvhMotion& motion, const std::vector<int>& frames, int reference_frame,
                  const BoneTemplateOptions& options, Eigen::MatrixX3d* V_rest, Eigen::MatrixX3i* F,
                  std::vector<int>* labels, std::vector<Eigen::MatrixX3d>* frame_vertices);

/// Joint positions (world m, #J x 3) of a frame under the same mapping as BoneTemplate.
Eigen::MatrixX3d BvhJointPositions(const BvhMotion& motion, int frame,
                                   const BoneTemplateOptions& options);

}  // namespace mvcap
