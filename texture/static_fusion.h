#pragma once
/// Fuses the per-frame colours of a take into one static texture, robust to frames where the
/// surface was wrongly seen (a limb occluding it, a misfit template): an iteratively reweighted
/// mean with Cauchy weights around the running estimate.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/types.hpp>
#include <vector>

#include "texture/frame_colours.h"

namespace mvcap {

struct StaticFusionOptions {
  /// Cauchy scale, grey levels: a frame whose colour is r away from the estimate weighs
  /// w / (1 + (r / robust_scale)^2).
  double robust_scale = 12.0;
  int iterations = 3;
  void Check() const;
};

/// Collects frames (colours quantised to 8 bits, weights to 8 bits on [0, kMaxWeight]) and fuses
/// them. Memory: 4 bytes per mapped texel and frame.
class StaticFusion {
 public:
  static constexpr float kMaxWeight = 4.0f;
  explicit StaticFusion(int num_texels) : n_(num_texels), seen_(num_texels, 0) {}

  /// Adds one frame (FrameColours of the same TexelMap): Quantise, then AddQuantised. Throws
  /// std::invalid_argument on a size mismatch.
  void Add(const FrameColours& frame);
  /// A frame's colours as the fusion stores them: B, G, R rounded to 8 bits and the weight as a
  /// level 0..255 for 0..kMaxWeight (any weight > 0 keeps at least level 1, so the texel stays
  /// textured). Safe to call from several threads.
  static void Quantise(const FrameColours& frame, std::vector<cv::Vec4b>* quantised);
  /// Appends one quantised frame (Quantise, or another fusion's quantised_frame) without seen
  /// flags (MarkSeen). Throws std::invalid_argument on a size mismatch.
  void AddQuantised(std::vector<cv::Vec4b> frame);
  /// ORs per-texel seen flags (FrameColours::seen, or ORed over several frames) into seen().
  /// Throws std::invalid_argument on a size mismatch.
  void MarkSeen(const std::vector<uint8_t>& seen);
  /// Adds one frame as another StaticFusion of the same TexelMap quantised it (its
  /// quantised_frame) and ORs in that fusion's seen flags: a chunk of frames coloured elsewhere
  /// fuses exactly as if added here. Throws std::invalid_argument on a size mismatch.
  void AddQuantised(const std::vector<cv::Vec4b>& frame, const std::vector<uint8_t>& seen);
  /// Frame k as added: B, G, R and the weight level (0..255 for 0..kMaxWeight) per texel.
  const std::vector<cv::Vec4b>& quantised_frame(int k) const { return frames_.at(k); }
  int frames() const { return static_cast<int>(frames_.size()); }

  /// The robust fused colour per texel and its total weight (0 = never textured), in parallel
  /// over texels (the result does not depend on `threads`).
  void Fuse(const StaticFusionOptions& options, std::vector<Eigen::Vector3f>* bgr,
            std::vector<float>* weight, int threads) const;

  /// Frame k's colours (as added, quantised) with holes (weight 0) and low-weight texels pulled
  /// towards `fallback` (the static texture): out = (w c + prior * s) / (w + prior).
  /// In parallel over texels on `threads` threads.
  void Frame(int k, const std::vector<Eigen::Vector3f>& fallback, float prior,
             std::vector<cv::Vec3b>* out, int threads = 1) const;

  /// Texels seen (depth test) by some camera in some frame.
  const std::vector<uint8_t>& seen() const { return seen_; }

 private:
  int n_;
  std::vector<std::vector<cv::Vec4b>> frames_;  // per frame: B, G, R, quantised weight
  std::vector<uint8_t> seen_;
};

/// Rounds a BGR colour to 8 bits.
cv::Vec3b ToBgr8(const Eigen::Vector3f& bgr);

}  // namespace mvcap
