#pragma once
/// Per-face view selection (Waechter, Moehrle and Goesele 2014): each face takes its colour from
/// one camera, chosen by a Markov random field that trades the quality of the view (data term)
/// against seams between faces coloured by different cameras (Potts smoothness), minimised by
/// iterated conditional modes.

#include <Eigen/Core>
#include <vector>

#include "texture/camera_view.h"
#include "texture/face_adjacency.h"

namespace mvcap {

struct ViewSelectionOptions {
  /// Potts cost of an edge whose two faces pick different cameras, relative to the data term of
  /// a face (data costs are 1 - quality / best quality of the face, in [0, 1]).
  double smoothness = 0.3;
  int iterations = 6;  ///< ICM sweeps
  void Check() const;
};

/// Chooses a camera (index into `views`) per face, or -1 when no view sees it. Quality of a view
/// for a face: the sampling weight (camera_view.h) at its centroid and corners, times the face's
/// projected area in pixels (Waechter's data term favours close, frontal, unoccluded views).
/// `neighbours` is #F x 3 adjacent faces through each edge (-1 = none; FaceAdjacency()).
Eigen::VectorXi SelectViews(const std::vector<CameraView>& views, const Eigen::MatrixX3i& F,
                            const Eigen::MatrixX3i& neighbours, const ViewWeightOptions& weights,
                            const ViewSelectionOptions& options);

}  // namespace mvcap
