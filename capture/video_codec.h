#pragma once
/// Codecs a take's videos are recorded with.

#include <optional>
#include <string>

namespace mvcap {

enum class VideoCodec {
  kFfv1,   ///< FFV1 lossless (gray or BGR0), intra-only
  kMjpeg,  ///< Motion JPEG at a quality (yuvj420p; lossy)
  kRaw,    ///< uncompressed rawvideo (gray or bgr24)
  /// FFmpeg's HuffYUV variant, lossless (gray or planar GBR), intra-only, Huffman tables per
  /// frame: about a third of FFV1's encoder CPU for 2-3x its size (the console's default).
  kFfvhuff,
};

/// "ffv1", "mjpeg", "raw", "ffvhuff".
const char* VideoCodecName(VideoCodec codec);
/// Parses a VideoCodecName(); std::nullopt for anything else.
std::optional<VideoCodec> ParseVideoCodec(const std::string& name);
/// True for codecs that give back the recorded pixels exactly.
inline bool IsLossless(VideoCodec codec) { return codec != VideoCodec::kMjpeg; }

}  // namespace mvcap
