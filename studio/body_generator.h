#pragma once
/// Procedural human bodies for the synthetic studio: a standard-joint skeleton and a watertight
/// skinned surface around it (docs/conventions.md: world z up, metres, floor z = 0, the
/// performer faces +y at rest, their left is -x).
///
/// The surface is the zero set of a smooth union (polynomial smooth-min) of signed distances to
/// round cones (limbs, neck) and ellipsoids (pelvis, abdomen, chest, head, hands, feet), plus
/// optional seeded bumps. It is polygonized by marching tetrahedra on a Freudenthal lattice
/// (no ambiguous cases, so the result is a closed 2-manifold), welded, decimated to a triangle
/// budget by quadric edge collapse (OpenMesh, topology preserving), then relaxed tangentially
/// with every vertex projected back onto the iso-surface. The result is checked to be one
/// closed, consistently outward-oriented, genus-0 component.

#include <cstdint>
#include <string>

#include "deform/skeleton.h"
#include "deform/skinned_mesh.h"

namespace mvcap {

/// Body shape and meshing parameters. Same parameters -> bit-identical body.
struct BodyParams {
  double height_m = 1.75;             ///< sole to top of head at rest
  double girth_scale = 1.0;           ///< multiplies torso and limb radii (1 = canonical build)
  double shoulder_width_scale = 1.0;  ///< multiplies the shoulder joints' distance from the spine
  double leg_length_scale = 1.0;      ///< multiplies the hip height before scaling to height_m
  double arm_abduction_deg = 50.0;    ///< A-pose: angle of the straight arms from the vertical
  double grid_spacing_m = 0.015;      ///< marching-tetrahedra lattice spacing
  int target_triangles = 3500;        ///< triangle budget after decimation (even, >= 500)
  int relax_iterations = 8;           ///< tangential relaxation + projection sweeps
  double surface_detail_m = 0.0;      ///< amplitude of seeded bumps; 0 for a smooth surface
  double detail_wavelength_m = 0.05;  ///< mean wavelength of the bumps
  double skin_falloff_m = 0.012;      ///< skinning weights fall off as exp(-d / falloff)
  uint64_t seed = 1;                  ///< seeds the bumps (only they are random)

  /// Throws std::invalid_argument naming the first out-of-range field.
  void Check() const;
  /// The template body: canonical 1.75 m build, smooth, about 3.5k triangles.
  static BodyParams Template();
  /// The scan body: 5% taller, 8% more girth, broader shoulders, 1-3 mm seeded bumps, about 30k
  /// triangles (a laser-scan-like surface; its skinning is ground truth for evaluation only).
  static BodyParams Scan();
};

/// Figures of one generation (for reports and benchmarks; timings are process CPU seconds).
struct BodyReport {
  int lattice_triangles = 0;  ///< triangles out of marching tetrahedra
  int triangles = 0;          ///< after decimation
  int vertices = 0;
  double height_m = 0.0;   ///< max z of the final surface (soles at 0)
  double volume_m3 = 0.0;  ///< enclosed volume
  int inverted_faces = 0;  ///< faces whose normal opposes their vertices' surface
                           ///< normals (0 after untangling)
  double polygonize_seconds = 0.0, decimate_seconds = 0.0, relax_seconds = 0.0, skin_seconds = 0.0,
         total_seconds = 0.0;
  std::string BriefReport() const;
};

/// The rest skeleton of a body (standard joints, world metres, soles at z = 0 up to the shift
/// GenerateBody applies to put the lowest vertex exactly on the floor: under 1 mm for smooth
/// bodies, up to about 3 mm with bumps).
/// Cheap: no surface is built. Calls params.Check().
Skeleton BodySkeleton(const BodyParams& params);

/// Generates a body: mesh (#V x 3 world metres, #F x 3 CCW from outside), its standard
/// skeleton (19 joints, every joint inside the surface), per-vertex segment labels and up to 4
/// skinning weights per vertex (smooth across joints, summing to 1). The lowest vertex is at
/// z = 0 exactly. Calls params.Check(); throws std::runtime_error if the polygonized surface is
/// not one closed genus-0 component (a parameter set too coarse for the thin parts).
/// Deterministic: single-threaded, no unordered iteration.
SkinnedMesh GenerateBody(const BodyParams& params, BodyReport* report = nullptr);

}  // namespace mvcap
