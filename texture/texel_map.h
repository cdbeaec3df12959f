#pragma once
/// The texels of an atlas that carry surface: for each, the face and barycentric coordinates of
/// the surface point it samples; and colour dilation into the charts' padding.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "texture/atlas.h"

namespace mvcap {

/// Texels whose centre lies in a face's UV triangle ("interior" texels), followed by the empty
/// texels within `ring_texels` of a triangle ("ring" texels, barycentrics of the nearest point of
/// the nearest face), so bilinear lookups at a chart's edge read real samples.
struct TexelMap {
  int width = 0, height = 0;
  std::vector<int32_t> texel;  ///< row * width + column, per mapped texel
  std::vector<int32_t> face;   ///< face index per mapped texel
  std::vector<float> b1, b2;   ///< barycentrics of F(face, 1) and F(face, 2); b0 = 1 - b1 - b2
  int num_interior = 0;        ///< texels [0, num_interior) are interior, the rest ring
  cv::Mat index;               ///< CV_32S height x width: mapped texel index, -1 where empty

  int size() const { return static_cast<int>(texel.size()); }
};

/// Rasterizes every face's UV triangle at texel centres (a texel on an edge shared by two faces
/// goes to the lower face index), then adds the ring texels. Throws std::invalid_argument when
/// the atlas is inconsistent with `num_faces`.
TexelMap BuildTexelMap(const Atlas& atlas, int num_faces, double ring_texels = 1.0);

/// Colour dilation into the padding: every empty texel within `radius_texels` of a mapped texel
/// copies the colour of the nearest mapped texel (Euclidean), so mip-maps and bilinear lookups at
/// a chart's edge do not read the background. Built once per atlas, applied per frame.
struct PaddingPlan {
  std::vector<int32_t> target;  ///< row * width + column of the padding texel
  std::vector<int32_t> source;  ///< mapped texel index (into TexelMap) it copies
};
PaddingPlan BuildPaddingPlan(const TexelMap& map, double radius_texels);

/// Gives every mapped texel with weight 0 (no camera coloured it: soles, armpits) the colour of
/// the nearest mapped texel with weight > 0 (Euclidean in the atlas); returns how many were
/// filled. Nothing changes when no texel has weight.
int FillUntextured(const TexelMap& map, const std::vector<float>& weight,
                   std::vector<Eigen::Vector3f>* bgr);

/// Writes mapped colours (`colours`, one BGR per mapped texel) and the padding into `atlas`
/// (CV_8UC3 height x width, allocated; texels neither mapped nor padding get `background`).
void PaintAtlas(const TexelMap& map, const PaddingPlan& plan, const std::vector<cv::Vec3b>& colours,
                const cv::Vec3b& background, cv::Mat* atlas);

}  // namespace mvcap
