#pragma once
/// The colours of an atlas's texels in one frame, from the cameras' views of the mesh: per-texel
/// weighted blending (Carranza et al. 2003) or per-face view selection (Waechter et al. 2014).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "texture/camera_view.h"
#include "texture/colour_correction.h"
#include "texture/texel_map.h"
#include "texture/view_selection.h"

namespace mvcap {

enum class ColourMethod {
  kBlend,          ///< every view that sees the texel, weighted (camera_view.h)
  kViewSelection,  ///< the face's selected view only (falls back to blending where it is hidden)
};
/// "blend" / "select".
const char* ColourMethodName(ColourMethod method);
/// Parses "blend" / "select"; false for anything else.
bool ParseColourMethod(const std::string& name, ColourMethod* method);

struct FrameColourOptions {
  /// View selection measured better on the fixture's held-out camera (static texture).
  ColourMethod method = ColourMethod::kViewSelection;
  ViewWeightOptions weights;
  ViewSelectionOptions selection;
  int threads = 2;  ///< worker threads over texels
  void Check() const;
};

/// Per mapped texel (TexelMap order): colour (BGR grey levels), total weight (0 = no camera saw
/// it in a usable way) and whether any camera saw the surface point at all (depth test passed,
/// even if outside the image silhouette).
struct FrameColours {
  std::vector<Eigen::Vector3f> bgr;
  std::vector<float> weight;
  std::vector<uint8_t> seen;
};

/// Colours the mapped texels from `views` (one per camera, prepared for this frame's mesh).
/// `neighbours` is FaceAdjacency(F) (used by view selection). Every texel of `out` is written;
/// its vectors keep their memory when `out` is reused for another frame.
void ColourFrame(const TexelMap& map, const Eigen::MatrixX3i& F, const Eigen::MatrixX3i& neighbours,
                 const std::vector<CameraView>& views, const FrameColourOptions& options,
                 FrameColours* out);

/// Surface points (every `stride`-th mapped texel) seen by >= 2 views, for colour correction.
/// Appends to `points`; camera indices are indices into `views`.
void CollectCorrespondences(const TexelMap& map, const Eigen::MatrixX3i& F,
                            const std::vector<CameraView>& views, const ViewWeightOptions& weights,
                            int stride, std::vector<Correspondence>* points);

}  // namespace mvcap
