#pragma once
/// Colour continuity of a textured mesh across chart seams, against the same measure inside charts.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "texture/atlas.h"

namespace mvcap {

/// For every mesh edge shared by two faces, three points along the edge are looked up (bilinear)
/// in each face's UV triangle, half a texel inside that face; the jump is the mean absolute
/// difference of the two colours over B, G, R (grey levels). Edges whose faces lie in different
/// charts are seams; the others give the in-chart jump (two samples one texel apart).
struct SeamJumps {
  double seam_mean = 0;
  double in_chart_mean = 0;
  int seam_edges = 0;
  int in_chart_edges = 0;
};

/// UV (texels) of the point at parameter t along face f's edge k (from corner k to k + 1), moved
/// half a texel towards the UV triangle's centroid (the centroid itself for a triangle smaller
/// than that), so a bilinear lookup there reads the face's own side of a seam.
Eigen::Vector2d InsideEdgePoint(const Atlas& atlas, int f, int k, double t);

/// The corner j of face g whose edge (j, j + 1) is face f's edge k reversed; -1 if none.
int SharedEdgeCorner(const Eigen::MatrixX3i& F, int f, int k, int g);

/// Throws std::invalid_argument when the atlas or its image do not match the mesh. Edges whose
/// faces are both untextured (`textured` texels are not checked: pass the dilated atlas) count.
SeamJumps MeasureSeams(const Eigen::MatrixX3i& F, const Atlas& atlas, const cv::Mat& atlas_image);

}  // namespace mvcap
