#pragma once
/// Templates from glTF 2.0 skinned meshes (.glb / .gltf): the first skinned mesh node, mapped to
/// the standard joints (docs/conventions.md, "Skeletons and joints"), as a SkinnedMesh the
/// tracker can fit; and the inverse, a SkinnedMesh written as a skinned .glb.
///
/// Frames: mvcap's one glTF convention (docs/conventions.md, "glTF axes"; deform/gltf_axes.h):
/// the writer maps world points with GltfFromWorld ((x, y, z) -> (x, z, -y), as Blender's
/// exporter), so a written template faces glTF's -z and lands in Blender in mvcap's world. The
/// reader maps with WorldFromGltf and then turns a rig whose performer faces -y (glTF-spec +z
/// front, Mixamo) half a turn about z, so every template read faces +y with its left on -x.
/// Units: metres in both.

#include <string>
#include <vector>

#include "deform/skinned_mesh.h"

namespace mvcap {

/// Options of ReadGltfTemplate.
struct GltfTemplateOptions {
  /// Vertices closer than this (m, after skinning to the rest pose) are welded into one, so a
  /// mesh an exporter split at seams or shading edges is one surface again. 0 welds only
  /// bit-identical positions; negative disables welding.
  double weld_tolerance_m = 1e-6;
  /// Influences below this weight (after folding unmapped bones) are dropped before the
  /// 4 largest are kept and renormalized.
  double min_weight = 1e-6;

  /// Throws std::invalid_argument naming the first out-of-range field.
  void Check() const;
};

/// What ReadGltfTemplate found and how it mapped the bones.
struct GltfTemplateReport {
  std::string node_name;                ///< the skinned mesh node that was read
  int gltf_vertices = 0;                ///< vertices in the file's primitives (before welding)
  int vertices = 0, triangles = 0;      ///< of the template
  std::vector<std::string> bone_names;  ///< every skin joint, in the skin's order
  std::vector<std::string> mapped_to;   ///< per bone: its standard joint, or "(folded into X)"
  int unmapped_bones = 0;
  double height_m = 0.0;  ///< max z - min z of the template's vertices
  std::string BriefReport() const;
};

/// The standard joint a bone name maps to, or -1 (the name alone; ReadGltfTemplate also uses
/// the rig's other names to pick between candidates). Understands the standard names
/// ("left_elbow"), plain and Mixamo names ("LeftForeArm", "mixamorig:LeftForeArm", "Hips",
/// "Spine2"), Blender/Rigify names ("forearm.L", "DEF-thigh.R", "spine.003") and common
/// variants ("L_UpperArm", "lowerleg_r"). `rigify` selects Rigify's spine chain (spine = pelvis,
/// spine.001 = spine, ...), used when the rig has a "spine.001". Clavicles ("LeftShoulder" in
/// Mixamo, "shoulder.L" in Rigify) are not the shoulder joint: they map to -1 when an upper-arm
/// bone exists, which ReadGltfTemplate decides. Returns candidates in priority order through
/// `priority` (0 = best) when non-null.
int StandardJointForBoneName(const std::string& bone_name, bool rigify, int* priority = nullptr);

/// Reads the first skinned mesh node (scene order, then node order) of a glTF 2.0 file: every
/// triangle primitive's POSITION, indices, JOINTS_n/WEIGHTS_n, the skin's joints and
/// inverseBindMatrices, and the node hierarchy with its transforms. The mesh is skinned to the
/// pose the file's node transforms describe (its bind pose for an unanimated export; the mesh
/// node's own transform is ignored, as the glTF spec says for skinned meshes), converted
/// to mvcap's frame (see the file comment), and welded (options). Bones map to standard joints
/// by name (StandardJointForBoneName); an unmapped bone's weights go to its nearest mapped
/// ancestor (pelvis if it has none: a root bone above the hips). Every standard joint's nearest
/// mapped ancestor must be its standard parent. The result's skeleton is the 19 standard joints
/// at the mapped nodes' positions with world-aligned rest frames (deform/skeleton.h), weights are
/// the 4 largest folded influences renormalized, and labels the dominant joint per vertex.
/// Returns false, `*skinned` unchanged, with one line naming the file for: unreadable or
/// invalid glTF, no node with a mesh and a skin, a skin without joints, a primitive without
/// POSITION or JOINTS_0/WEIGHTS_0 or not triangles, a vertex without weight, standard joints no
/// bone maps to (named), a mapped joint under the wrong parent. Throws std::invalid_argument if
/// options are invalid or `skinned` is null.
bool ReadGltfTemplate(const std::string& path, const GltfTemplateOptions& options,
                      SkinnedMesh* skinned, std::string* error,
                      GltfTemplateReport* report = nullptr);

/// Writes a SkinnedMesh as a skinned binary glTF (.glb): one node per joint (named as the
/// skeleton, translation = rest offset, no rotation), the mesh (POSITION float, indices uint32,
/// JOINTS_0 uint16, WEIGHTS_0 float) on a node with a skin whose inverse bind matrices are the
/// inverse rest transforms. Coordinates go through GltfFromWorld (file comment).
/// Through a temporary name renamed into place; returns false with one line naming the file on
/// failure. Throws std::invalid_argument if `skinned` breaks its invariants.
bool WriteGltfTemplate(const std::string& path, const SkinnedMesh& skinned, std::string* error);

}  // namespace mvcap
