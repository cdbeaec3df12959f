#pragma once
/// Image formation of the synthetic studio for one camera: room + lit, textured body + its soft
/// floor shadow + sensor noise, the body's exact silhouette, and clean plates.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>

#include "calibration/camera.h"
#include "render/body_appearance.h"
#include "render/lighting.h"
#include "render/rasterizer.h"
#include "render/room.h"

namespace mvcap {

/// Renders one camera's view. The constructor precomputes the noise-free room radiance (n x n
/// exact rays per pixel, box-filtered) and every pixel's floor point; per-frame calls then only
/// add the shadow, the body and noise. Radiance images are CV_32FC3 BGR in grey levels (8-bit
/// scale, not clamped). All outputs are deterministic functions of the inputs and the seed.
///
/// A frame with a calibration board in front of (or behind) the performer:
///   RasterBuffers buffers;
///   renderer.RenderRadiance(V, F, labels, {}, &radiance, &silhouette, &buffers);
///   RenderPlanarTexture(renderer.camera(), world_from_board, texture, w, h, options, &radiance,
///                       &buffers.depth);   // depth-tested against the body
///   cv::Mat bgr = renderer.Expose(radiance, seed);
/// (the board casts no shadow; the silhouette is the body's alone).
class SceneRenderer {
 public:
  struct Options {
    Room room;
    Lighting lighting;
    BodyAppearance body;
    RasterOptions raster;
    /// Sensor noise, standard deviation in 8-bit grey levels per pixel and channel (>= 0).
    double noise_sigma = 2.0;
    /// n x n rays per pixel for the room (anti-aliasing of its texture), 1..8.
    int room_supersampling = 2;

    /// Throws std::invalid_argument on any invalid member.
    void Check() const;
  };

  /// Copies `camera` (checked; its centre must lie inside the room, else std::invalid_argument).
  SceneRenderer(const Camera& camera, const Options& options);

  const Camera& camera() const { return camera_; }
  const Options& options() const { return options_; }
  /// Noise-free room radiance, CV_32FC3 image_height x image_width.
  const cv::Mat& RoomRadiance() const { return room_radiance_; }

  /// Noise-free radiance of the room with the body and its floor shadow.
  /// @param V_in_world     #V x 3 body vertices, world metres (inside the room).
  /// @param F              #F x 3 faces, counter-clockwise seen from outside.
  /// @param face_labels    #F labels indexing options.body.label_albedo_bgr, or empty (all -1).
  /// @param texture_coords #V x 3 coordinates (metres) that carry the fabric texture, e.g. the
  ///                       rest-pose vertices so it moves with the body; empty = V_in_world.
  /// @param radiance       out, CV_32FC3.
  /// @param silhouette     out (optional), CV_8U 0/255, exactly the pixels whose centre the body
  ///                       covers (Rasterize coverage; no anti-aliasing in the colour image
  ///                       either).
  /// @param buffers        out (optional), the rasterizer's buffers.
  void RenderRadiance(const Eigen::MatrixX3d& V_in_world, const Eigen::MatrixX3i& F,
                      const Eigen::VectorXi& face_labels, const Eigen::MatrixX3d& texture_coords,
                      cv::Mat* radiance, cv::Mat* silhouette,
                      RasterBuffers* buffers = nullptr) const;

  /// A colour frame: RenderRadiance() then Expose(radiance, seed). `bgr` becomes CV_8UC3.
  void RenderFrame(const Eigen::MatrixX3d& V_in_world, const Eigen::MatrixX3i& F,
                   const Eigen::VectorXi& face_labels, const Eigen::MatrixX3d& texture_coords,
                   uint64_t seed, cv::Mat* bgr, cv::Mat* silhouette) const;

  /// Sensor noise (options.noise_sigma) + 8-bit quantization of any radiance image (e.g. a frame
  /// with a calibration board composited by RenderPlanarTexture), using the frame noise stream
  /// of `seed`. CV_32FC3 in, CV_8UC3 out.
  cv::Mat Expose(const cv::Mat& radiance, uint64_t seed) const;

  /// A clean plate: the room alone with its own noise realization. The plate stream of a seed
  /// differs from its frame stream, so RenderCleanPlate(s) and RenderFrame(..., s, ...) never
  /// share noise. CV_8UC3.
  cv::Mat RenderCleanPlate(uint64_t seed) const;

 private:
  Camera camera_;
  Options options_;
  cv::Mat room_radiance_;  // CV_32FC3
  cv::Mat floor_xy_;       // CV_32FC2, floor point of the pixel-centre ray, NaN off the floor
};

}  // namespace mvcap
