#pragma once
/// Texturing in chunks of frames as a map-reduce: the colour correction estimated once per take
/// (over frames spread over the whole take, as one run does), each chunk's frames coloured and
/// quantised (StaticFusion's 4 bytes per texel and frame: the robust fusion's whole input, since
/// its reweighting needs every frame's colour, not a partial sum), and one combine that fuses all
/// chunks' frames in take order. The combine's fusion reads exactly what one run's would, so the
/// static texture and the dynamic atlases are bit-identical to one run's.
///
/// corrections.json: {"format": "mvcap-colour-corrections", "version": 1, "cameras": [names],
/// "gain_bgr": [[b, g, r] per camera], "offset_bgr": [...], "points", "rms_before_grey",
/// "rms_after_grey"}; floats written to round-trip exactly.
///
/// colours.bin (little-endian): char[8] "MVCAPTC\0", uint32 version (1), uint32 texels n,
/// uint32 frames m, int32 take frame[m], uint8 seen[n], then m x n x 4 bytes (B, G, R, weight
/// level), then uint64 FNV-1a of every byte before it.

#include <cstdint>
#include <opencv2/core/types.hpp>
#include <string>
#include <vector>

#include "texture/camera_view.h"
#include "texture/colour_correction.h"

namespace mvcap {

/// The quantised colours of a chunk's frames (StaticFusion::quantised_frame) and the texels some
/// camera saw in them.
struct FusionChunk {
  std::vector<int> frames;                      ///< take frames, increasing
  std::vector<uint8_t> seen;                    ///< per texel
  std::vector<std::vector<cv::Vec4b>> colours;  ///< per frame, per texel
};

/// Writes / reads corrections.json (one correction per camera name, in order). Read checks the
/// format and that the cameras are `cameras`; false with one line naming the file otherwise.
bool WriteColourCorrections(const std::string& path, const std::vector<std::string>& cameras,
                            const std::vector<ColourCorrection>& corrections,
                            const ColourCorrectionSummary& summary, std::string* error);
bool ReadColourCorrections(const std::string& path, const std::vector<std::string>& cameras,
                           std::vector<ColourCorrection>* corrections,
                           ColourCorrectionSummary* summary, std::string* error);

/// Writes / reads colours.bin (a temporary name, then renamed). Read refuses a file of another
/// format or version, a truncated or corrupted one (checksum) and one of another texel count
/// than `num_texels` (another atlas), with one line naming the file.
bool WriteFusionChunk(const std::string& path, const FusionChunk& chunk, std::string* error);
bool ReadFusionChunk(const std::string& path, int num_texels, FusionChunk* chunk,
                     std::string* error);

}  // namespace mvcap
