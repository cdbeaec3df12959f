#pragma once
/// A texture atlas of a triangle mesh: per-corner texture coordinates grouped into charts, either
/// taken from the mesh's own UVs or built by projecting face groups onto planes and packing them.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "deform/mesh_io.h"

namespace mvcap {

/// Texture coordinates of a mesh. Coordinates are in texels with the image convention of
/// docs/conventions.md: the centre of texel (column i, row j) is (i, j), the atlas covers
/// [-0.5, width - 0.5] x [-0.5, height - 0.5], row 0 is the top row of the PNG.
/// glTF's normalised (u, v) is ((x + 0.5) / width, (y + 0.5) / height); OBJ's vt flips v.
struct Atlas {
  int width = 0;               ///< texels
  int height = 0;              ///< texels
  Eigen::MatrixX2d uv;         ///< #UV x 2 texel coordinates
  Eigen::MatrixX3i F_uv;       ///< #F x 3 indices into uv, corners in the order of the mesh's F
  Eigen::VectorXi face_chart;  ///< #F chart index of every face, 0 .. num_charts - 1
  int num_charts = 0;

  /// Throws std::invalid_argument when sizes or indices are inconsistent with `num_faces`.
  void Check(int num_faces) const;
};

struct AtlasOptions {
  int size_texels = 2048;  ///< square atlas side
  int padding_texels = 2;  ///< empty texels kept around every chart (colours dilate into them)
  /// Faces with fewer members than this in a chart are moved to a neighbouring chart when that
  /// chart's direction is within max_merge_angle_deg of their normal (fewer, larger charts).
  int min_chart_faces = 8;
  double max_merge_angle_deg = 70.0;

  void Check() const;
};

/// Figures of an atlas, measured on the mesh it was built for.
struct AtlasSummary {
  int num_charts = 0;
  double fill = 0;  ///< share of the atlas area covered by charts (UV area / atlas area)
  /// Texel density (texels per metre, sqrt(UV area / surface area)) per chart: max / min over
  /// charts, area-weighted per chart. 1 = uniform.
  double density_spread = 0;
  double mean_density_texels_per_m = 0;
  /// Stretch per face: ratio of the larger to the smaller singular value of the surface-to-UV
  /// Jacobian (1 = conformal). Worst over faces and the area-weighted mean.
  double worst_stretch = 0;
  double mean_stretch = 0;
  /// Faces whose UV triangle is degenerate (zero area) while their surface is not.
  int degenerate_faces = 0;
  std::string BriefReport() const;
};

/// Builds an atlas for `mesh` (the surface in a reference pose, world metres). Every face is
/// assigned to the projection direction of `directions` (unit world vectors, pointing from the
/// surface towards the viewer) most aligned with its normal; connected faces with the same
/// direction form a chart, flattened by orthographic projection along that direction (stretch
/// 1 / cos(angle to the direction)). Charts are packed by rows (tallest first) at the largest
/// uniform density that fits, each with options.padding_texels free texels around it.
/// `directions` may be empty: then the 6 axis directions and the 8 horizontal diagonals are used.
/// Throws std::invalid_argument on an empty mesh or invalid options.
Atlas BuildAtlas(const TriMesh& mesh, const std::vector<Eigen::Vector3d>& directions,
                 const AtlasOptions& options);

/// Density spread and stretch of `atlas` on `mesh` (its own or another pose with the same F).
AtlasSummary SummarizeAtlas(const TriMesh& mesh, const Atlas& atlas);

/// Sets `atlas->face_chart` and `num_charts` from its F_uv: the connected components of faces
/// sharing an edge of UV corners (the islands of a mesh's own UVs).
void SetChartsFromUvConnectivity(Atlas* atlas);

/// Reads an OBJ with texture coordinates (`v`, `vt`, `f v/vt[/vn]`; polygons fan-triangulated)
/// through deform/obj_file.h: the mesh and its atlas (vt scaled to a width x height atlas, v
/// flipped to rows; charts by SetChartsFromUvConnectivity). Returns false with a one-line
/// message naming the file (and line) when ReadObjFile refuses it (a malformed or out-of-range
/// v, vt or index), it has no faces, or a face corner has no vt.
bool ReadObjWithUvs(const std::string& path, int width, int height, TriMesh* mesh, Atlas* atlas,
                    std::string* error);

/// Projection directions for charts from the cameras: for each camera centre c, the horizontal
/// unit vector from `body_centre` towards c (z ignored; cameras straight above give +z), plus
/// straight up (+z) and down (-z).
std::vector<Eigen::Vector3d> ChartDirectionsFromCameras(
    const std::vector<Eigen::Vector3d>& camera_centres, const Eigen::Vector3d& body_centre);

}  // namespace mvcap
