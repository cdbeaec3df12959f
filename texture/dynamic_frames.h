#pragma once
/// The dynamic atlases of a textured take: per frame, the frame's fused colours pulled towards
/// the static texture, seam-levelled, handed to a sink in frame order. Frames are made in
/// parallel (one frame per worker thread) while the sink runs in order, one frame at a time.

#include <functional>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "texture/seam_levelling.h"
#include "texture/static_fusion.h"

namespace mvcap {

/// Called for each frame of a dynamic texturing with the frame's texel colours (TexelMap order).
using DynamicFrameSink =
    std::function<bool(int frame, const std::vector<cv::Vec3b>& bgr, std::string* error)>;

/// What MakeDynamicFrames measured.
struct DynamicFramesSummary {
  /// Mean over the frames of the seam jump before and after levelling (grey levels); the other
  /// fields are the last frame's. All zero without a leveller.
  SeamLevellingSummary levelling;
  double make_s = 0;  ///< seconds making frames (fusion frame and levelling), summed over threads
  double sink_s = 0;  ///< seconds in the sink (serial)
};

/// For every frame k of `fusion` (0..fusion.frames()-1): fusion.Frame(k, static_bgr, prior),
/// then leveller->Level (when `leveller` is not null), then sink(take_frames[k], colours).
/// Frames are made on up to `threads` threads, each frame on one thread; the sink is called in
/// frame order, never twice at once, so its output and the summary do not depend on `threads`.
/// Returns false with the sink's error (later frames are not passed to it). Throws
/// std::invalid_argument when take_frames does not have one entry per fused frame.
bool MakeDynamicFrames(const StaticFusion& fusion, const std::vector<Eigen::Vector3f>& static_bgr,
                       float prior, const SeamLeveller* leveller,
                       const std::vector<int>& take_frames, int threads,
                       const DynamicFrameSink& sink, DynamicFramesSummary* summary,
                       std::string* error);

}  // namespace mvcap
