#pragma once
/// Marker pairs between a moving template and a scan (docs/conventions.md, "Markers for
/// deformation: markers.json"), their file IO, validation, proposal of scan partners and the
/// automatic default marker set.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvcap {

/// One marker pair: a template vertex (or template point index for a point-cloud template), its
/// partner scan vertex, and a positive weight. Indices are 0-based.
struct MarkerPair {
  int template_vertex = -1;
  int scan_vertex = -1;
  double weight = 1.0;
};

/// Reads {"markers": [{"template": i, "scan": j, "weight": w}, ...]} ("weight" optional, 1).
/// Returns false with one line naming the file and the entry on a parse error, a missing or
/// non-integer index, an index outside 0..2^31-1, or a weight that is not finite and > 0. Does
/// not check indices against meshes (see ValidateMarkers).
bool ReadMarkers(const std::string& path, std::vector<MarkerPair>* markers, std::string* error);

/// Writes markers.json through a temporary file renamed into place.
bool WriteMarkers(const std::string& path, const std::vector<MarkerPair>& markers,
                  std::string* error);

/// Checks markers against the template point count and the scan vertex count: at least 4 pairs,
/// indices in range, no repeated template or scan vertex, weights finite and > 0. Returns false
/// with one line naming the first bad marker (its position in the list and its vertex).
bool ValidateMarkers(const std::vector<MarkerPair>& markers, int num_template_points,
                     int num_scan_vertices, std::string* error);

/// For each template point (K x 3, in the scan's frame after alignment) the closest scan vertex
/// (brute force, O(K #V)); K entries. Two template points may propose the same scan vertex:
/// the later one then takes the closest vertex not yet taken, so the result has no duplicates.
std::vector<int> ProposeScanPartners(const Eigen::MatrixX3d& template_points,
                                     const Eigen::MatrixX3d& scan_V);

/// Like ProposeScanPartners, but each template point k only takes scan vertices whose segment
/// label is compatible with its own: scan_labels[v] equal to template_labels[k], or one the
/// parent of the other (parents indexes labels, -1 for the root). A point without a compatible
/// untaken vertex takes the closest untaken one. Keeps a marker on one leg from taking the
/// other leg's inner thigh where the legs are close. Throws std::invalid_argument on size
/// mismatches.
std::vector<int> ProposeScanPartnersBySegment(const Eigen::MatrixX3d& template_points,
                                              const std::vector<int>& template_labels,
                                              const Eigen::MatrixX3d& scan_V,
                                              const std::vector<int>& scan_labels,
                                              const std::vector<int>& parents);

/// Like ProposeScanPartnersBySegment, but each template point k looks along the ray from
/// origins.row(k) (a point on its bone's axis, e.g. the point's projection onto it) through the
/// point: among the compatible untaken scan vertices within a narrow cone about the ray
/// (distance from the ray at most cone_slope times the distance along it plus cone_width_m),
/// those within cone_width_m of the first along the ray (the skin where the ray leaves the
/// limb), and of them the one nearest the ray. A closest-point
/// rule lets a forearm's marker take the thigh's skin where an A-posed hand hangs beside it;
/// the ray stays on the limb's own skin. A point whose cone holds no compatible vertex takes the
/// closest compatible one. Throws std::invalid_argument on size mismatches.
std::vector<int> ProposeScanPartnersAlongRays(const Eigen::MatrixX3d& template_points,
                                              const Eigen::MatrixX3d& origins,
                                              const std::vector<int>& template_labels,
                                              const Eigen::MatrixX3d& scan_V,
                                              const std::vector<int>& scan_labels,
                                              const std::vector<int>& parents,
                                              double cone_slope = 0.25, double cone_width_m = 0.01);

struct DefaultMarkerOptions {
  Eigen::Vector3d front = Eigen::Vector3d::UnitY();  ///< the template's front direction
  /// Vertices whose distance to a joint is within this of the closest one form the joint's ring.
  double ring_tolerance_m = 0.03;
  bool mid_bone_markers = true;  ///< one extra marker half-way along each limb bone
  /// Rings at mid-bone instead of at the joints: every bone at least min_ring_bone_m long gets
  /// four markers half-way along it (front, back and both sides, perpendicular to the bone; a
  /// bone template needs its middle ring, BoneTemplateOptions::middle_ring), and only joints
  /// with no such bone (hands, feet, a head's end) keep their pair at the joint. Joint rings sit
  /// where the skin folds (the groin, the armpit, the back of the knee): with markers taken from
  /// Blender's own skinning of the MakeHuman body (CMU 94_01, 10 frames), joint rings lose
  /// 8-23% of the volume, mid-bone rings 2-8% (Blender's skinning gains 3%). `mvcap animate
  /// --bvh` uses them (partners from ProposeScanPartnersAlongRays, unmarked_joints from the
  /// registration): the worst volume change on 94_01 / 01_01 / 14_19 is -9.9 / -10.8 / -11.0%
  /// against -17.4 / -11.3 / -13.6% at the joints, no triangle flipped (4 at the joints on
  /// 14_19). Off here, for templates without a middle ring.
  bool mid_bone_rings = false;
  double min_ring_bone_m = 0.1;  ///< shorter bones (fingers, toes, a neck) get no ring
  /// Per joint (#J entries, or empty for none): template vertices labelled with a marked joint
  /// get no marker. For the joints a registered BVH holds at their rest rotation
  /// (RegisteredBvh::held_joints, a thumb): they ride with the wrist while the hand's chain to
  /// its longest finger turns by the BVH's finger channels (25-35 degrees on CMU 01_01), so
  /// markers on both, 2-3 cm apart, shear the hand and fold its fingertips over.
  std::vector<char> unmarked_joints;
  /// At most this many markers (the paper's 35-65): a skeleton with many joints (a CMU BVH has
  /// 31) keeps the farthest-point subset of its markers, started from the root's first marker.
  int max_markers = 65;
  /// Throws std::invalid_argument if front is zero, the tolerance or min_ring_bone_m is not
  /// positive or max_markers < 4.
  void Check() const;
};

/// The automatic default marker set (de Aguiar's "near anatomical joints and on the torso"),
/// or with options.mid_bone_rings rings at the middle of each long bone (see there):
/// for every joint two template vertices at the joint, one on the front and one on the back of
/// the ring of vertices closest to the joint (vertices of the joint's segment or its parent's
/// when `labels` is given), plus the left- and right-most vertex of that ring for the torso
/// joints (pelvis, spine, chest), plus one lateral vertex half-way along each bone from a joint
/// with exactly one child (limbs). For the 19 standard joints this gives 55 markers. V is the
/// template at rest (#V x 3), labels #V joint indices or empty, joints #J x 3 rest positions,
/// parents #J (-1 for the root). No marker is on a vertex labelled with one of
/// options.unmarked_joints. Returns distinct template vertex indices. Throws
/// std::invalid_argument on size mismatches.
std::vector<int> DefaultTemplateMarkers(const Eigen::MatrixX3d& V, const std::vector<int>& labels,
                                        const Eigen::MatrixX3d& joints,
                                        const std::vector<int>& parents,
                                        const DefaultMarkerOptions& options = {});

}  // namespace mvcap
