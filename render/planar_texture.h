#pragma once
/// Textured planar objects (calibration boards) composited into an image by exact per-pixel
/// ray-plane intersection.

#include <opencv2/core/mat.hpp>

#include "calibration/camera.h"
#include "calibration/rigid3.h"

namespace mvcap {

struct PlanarTextureOptions {
  /// n x n samples per pixel at offsets ((i + 0.5) / n - 0.5, (j + 0.5) / n - 0.5) px from the
  /// pixel centre (box-filter anti-aliasing); 1 samples the centre only. 1..16.
  int supersampling = 4;
  /// Multiplies texture values (grey levels), e.g. Lighting::Irradiance(plane normal) *
  /// exposure / 255 to light the board like the room.
  double gain = 1.0;
  /// Grey level shown by the back side (the plane's +z side), before gain.
  double back_grey = 128.0;

  /// Throws std::invalid_argument on supersampling outside 1..16 or a negative gain.
  void Check() const;
};

/// Composites a textured rectangle into `image`.
///
/// Plane frame (`world_from_plane`, metres): the rectangle is [0, width_m] x [0, height_m] x {0};
/// x runs along texture columns, y along texture rows (OpenCV image axes), z = x cross y. The
/// texture is seen on the plane's -z side (as calibration/board.h: the camera that sees the
/// pattern is on the board's -z side); a ray reaching the +z side sees a plain `back_grey`.
///
/// Texture convention (NOT the image pixel-centre convention): continuous texture coordinates
/// (u, v) in texture pixels with (0, 0) at the *outer corner* of the top-left texel; texel (c, r)
/// covers [c, c + 1] x [r, r + 1] and its centre is (c + 0.5, r + 0.5). The plane point of (u, v)
/// is (u * width_m / texture.cols, v * height_m / texture.rows, 0), so the texture exactly covers
/// the rectangle and the boundary between texels c - 1 and c lies at x = c * width_m / cols
/// (a chessboard corner drawn at texel boundary (c, r) is at plane point (c w/cols, r h/rows)).
/// Lookups are bilinear between texel centres, clamped at the border.
///
/// Each sample's ray is the exact inverse of the camera model (PixelUndistorter); a sample counts
/// when its ray meets the rectangle in front of the camera (and, with `depth`, nearer than
/// depth(pixel)). Pixel colour = (1 - a) * image + a * mean(sample colours), a = hit fraction.
///
/// @param texture  CV_8UC1, CV_8UC3, CV_32FC1 or CV_32FC3 (grey levels, BGR), non-empty.
/// @param image    in/out, CV_8UC3 or CV_32FC3 (grey levels), camera.image_height x width.
/// @param depth    optional in/out CV_32F z_in_cam (metres, +inf = empty) of the same size; where
///                 a >= 0.5 it becomes min(depth, mean hit depth).
/// @return coverage CV_8U: round(255 * a), 0 where the rectangle is not seen.
cv::Mat RenderPlanarTexture(const Camera& camera, const Rigid3d& world_from_plane,
                            const cv::Mat& texture, double width_m, double height_m,
                            const PlanarTextureOptions& options, cv::Mat* image,
                            cv::Mat* depth = nullptr);

}  // namespace mvcap
