#pragma once
/// Textures a mesh sequence (or one mesh in one frame) from a take's videos: colour correction
/// from a few frames, then per frame the cameras' views, per-texel colours and, across frames, a
/// robust static texture; optionally one dynamic atlas per frame with the same UVs.

#include <Eigen/Core>
#include <functional>
#include <map>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "capture/take.h"
#include "texture/colour_correction.h"
#include "texture/dynamic_frames.h"
#include "texture/frame_colours.h"
#include "texture/fusion_chunk.h"
#include "texture/seam_levelling.h"
#include "texture/static_fusion.h"
#include "texture/texel_map.h"

namespace mvcap {

struct TakeTexturingOptions {
  FrameColourOptions colour;
  bool colour_correction = true;
  ColourCorrectionOptions correction;
  int correction_frames = 6;  ///< frames spread over the sequence used for the estimate
  /// Correspondences per correction frame: every n-th interior texel, n chosen for about this many.
  int correction_points_per_frame = 15000;
  StaticFusionOptions fusion;
  /// Global seam levelling (texture/seam_levelling.h) of the static texture and of every
  /// dynamic frame; needs input.atlas.
  bool seam_levelling = true;
  SeamLevellingOptions levelling;
  /// Dynamic atlases: weight of the static texture in each frame's colour (fills the texels the
  /// frame does not see and steadies barely seen ones).
  float dynamic_static_prior = 0.02f;
  bool dynamic = false;
  /// Worker threads: over frames when there are several (each frame on one thread), over
  /// cameras and texels for one frame. The result does not depend on the count.
  int threads = 2;
  /// Frames the colour-correction pass decodes (it reads through the frames between the ones
  /// it uses) are kept for the colouring pass up to this many MiB, so that pass does not decode
  /// them again (8 cameras of 480x360: 4 MiB per frame); 0 keeps none.
  int decoded_frame_cache_mib = 1024;
  /// Texturing in chunks (texture/fusion_chunk.h). given_corrections: one per input camera,
  /// used instead of estimating them (the take's correction task). correction_only: stop after
  /// the estimate. colour_first/colour_end (take frames; -1 = no limit): colour only the input
  /// frames in [colour_first, colour_end) and stop before the fusion, with their quantised
  /// colours in result.chunk. given_chunks: fuse these chunks' colours (together the input
  /// frames, in order) instead of reading and colouring frames.
  const std::vector<ColourCorrection>* given_corrections = nullptr;
  bool correction_only = false;
  int colour_first = -1, colour_end = -1;
  const std::vector<FusionChunk>* given_chunks = nullptr;
  void Check() const;
};

/// What to texture. `cameras[k]` is the rig camera whose frames are the take's camera
/// `take_camera[k]`. `V[i]` (#V x 3, world metres, faces F) is the mesh at take frame
/// `frames[i]` (increasing).
struct TakeTexturingInput {
  const Take* take = nullptr;
  std::vector<Camera> cameras;
  std::vector<int> take_camera;
  Eigen::MatrixX3i F;
  std::vector<int> frames;
  std::vector<Eigen::MatrixX3d> V;
  const TexelMap* map = nullptr;
  /// The atlas `map` was built from: needed for seam levelling (none: no levelling).
  const Atlas* atlas = nullptr;
  /// Optional image silhouette of camera k (index into cameras) for a frame; empty = none (the
  /// mesh's own coverage bounds the weights).
  std::function<cv::Mat(int frame, int k, const cv::Mat& image)> silhouette;
};

struct TakeTexturingResult {
  std::vector<ColourCorrection> corrections;  ///< per input camera
  ColourCorrectionSummary correction_summary;
  std::vector<Eigen::Vector3f> static_bgr;  ///< per mapped texel
  std::vector<float> static_weight;
  /// Texels no camera coloured, given their nearest textured neighbour's colour (FillUntextured).
  int filled_texels = 0;
  /// Interior texels textured (weight > 0 in some frame) over those seen by some camera
  /// (depth test), and those seen over all interior texels.
  double coverage = 0;
  double seen_fraction = 0;
  /// Seconds per stage. Frames are coloured in parallel over frames: read_frames is the serial
  /// read, prepare_views and colour_texels are summed over the worker threads, and
  /// colour_frames_wall is the wall time of the three together.
  std::map<std::string, double> timings_s;
  /// Seam levelling of the static texture, and the mean of its seam jumps over the dynamic
  /// frames (seam_jump_before / after; the other fields are the last frame's).
  SeamLevellingSummary levelling, dynamic_levelling;
  int frames = 0;
  FusionChunk chunk;  ///< options.colour_first/colour_end: the chunk's quantised colours
};

/// Runs the texturing. Returns false with one line naming the camera and frame when a frame
/// cannot be read (or the sink fails). Throws std::invalid_argument on inconsistent input.
bool TextureTake(const TakeTexturingInput& input, const TakeTexturingOptions& options,
                 const DynamicFrameSink& sink, TakeTexturingResult* result, std::string* error);

/// Prepares the views of every input camera in one frame (in parallel over cameras).
void PrepareViews(const TakeTexturingInput& input, int frame, const Eigen::MatrixX3d& V,
                  const std::vector<cv::Mat>& take_images,
                  const std::vector<ColourCorrection>& corr, int threads,
                  std::vector<CameraView>* views);

}  // namespace mvcap
