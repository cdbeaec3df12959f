#pragma once
/// The simplest texturing, as a baseline: every vertex takes the colour of the one camera that
/// sees it most frontally (no blending, no colour correction).

#include <Eigen/Core>
#include <vector>

#include "texture/camera_view.h"

namespace mvcap {

/// #V x 3 BGR colours: per vertex, the pixel (bilinear) of the visible view (depth test, inside
/// the silhouette, not grazing per `options`) with the largest cos of the viewing angle; (0, 0, 0)
/// where no view sees the vertex. Colour corrections of the views are not applied.
Eigen::MatrixX3d BestCameraVertexColours(const std::vector<CameraView>& views, int num_vertices,
                                         const ViewWeightOptions& options);

}  // namespace mvcap
