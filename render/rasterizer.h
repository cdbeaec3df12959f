#pragma once
/// CPU z-buffer rasterizer for triangle meshes seen by an mvcap::Camera (docs/conventions.md).
///
/// Conventions and approximations:
/// - Vertices are projected with the camera's full model (pinhole + OpenCV distortion, the same
///   formula as Camera::ProjectMany). Triangles are then filled with straight edges between the
///   projected vertices in the *distorted* image plane. The true image of a straight 3D edge is
///   slightly curved under distortion; the error is the chord sag, small for the small
///   triangles of body meshes: about L^2 / 8 * 6 |k1| r / f px for an L px edge at normalized
///   radius r, e.g. 0.04 px for a 13 px edge (5 cm at 2 m) at the image border with k1 = -0.28
///   (measured: 0.03 px worst outline error for a box of 3 cm triangles, tests/render).
/// - Coverage is sampled at pixel centres (integer coordinates, top-left pixel centre (0, 0)).
///   Vertex positions are snapped to 1/256 px (8 sub-pixel bits) and the edge functions are
///   evaluated exactly in 64-bit integers with the top-left fill rule, so triangles sharing an edge
///   neither double nor miss a pixel, and results do not depend on the order of float operations.
/// - Depth is z_in_cam interpolated perspective-correctly (1/z linear in the image plane; exact
///   for a pinhole camera, within the chord approximation under distortion). Ties in the
///   z-buffer keep the lower face index (the test is strictly "nearer than").
/// - A triangle with any vertex nearer than RasterOptions::near_m (z_in_cam) is *skipped*, not
///   clipped; so is a triangle with a vertex projecting outside the guard band |x|,|y| < 2^20 px,
///   and a triangle whose snapped image area is zero.
/// - Known limitation of the OpenCV distortion polynomial: far outside the calibrated field of
///   view it can fold back into the image; keep the mesh inside (or near) the field of view.
/// Everything is single-threaded and deterministic: same inputs, bit-identical buffers.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "calibration/camera.h"

namespace mvcap {

struct RasterOptions {
  /// Near plane, metres in the camera frame: triangles with a vertex at z_in_cam < near_m are
  /// skipped. Must be > 0.
  double near_m = 0.01;
  /// Skip triangles whose projection is clockwise, i.e. back faces of a mesh whose faces are
  /// counter-clockwise seen from outside (deform/mesh_io.h). Off by default: silhouettes need
  /// every face.
  bool cull_back_faces = false;

  /// Throws std::invalid_argument when near_m is not a positive finite number.
  void Check() const;
};

/// Per-pixel outputs of Rasterize(), all camera.image_height x camera.image_width.
struct RasterBuffers {
  cv::Mat depth;        ///< CV_32F, z_in_cam of the nearest surface, metres; +inf where empty.
  cv::Mat triangle_id;  ///< CV_32S, index into F of the visible face; -1 where empty.
  cv::Mat label;        ///< CV_16S, face_labels of the visible face, -1 where empty; left empty
                        ///< (label.empty()) when no labels were given.
  /// CV_32FC2, perspective-correct barycentric weights (b1, b2) of the visible face's 2nd and
  /// 3rd vertices (F(f, 1), F(f, 2)); b0 = 1 - b1 - b2. (0, 0) where empty. Interpolate any
  /// per-vertex attribute with InterpolateVertexAttribute().
  cv::Mat barycentric;
};

/// Rasterizes a mesh into `out` (buffers are (re)allocated with cv::Mat::create, so passing the
/// same RasterBuffers every frame reuses the memory).
/// @param camera       checked with Camera::Check().
/// @param V_in_world   #V x 3 vertex positions, world metres.
/// @param F            #F x 3 vertex indices into V (throws std::invalid_argument if out of range).
/// @param face_labels  #F labels in [-1, 32767] (CV_16S output), or empty for no label buffer.
void Rasterize(const Camera& camera, const Eigen::MatrixX3d& V_in_world, const Eigen::MatrixX3i& F,
               const Eigen::VectorXi& face_labels, const RasterOptions& options,
               RasterBuffers* out);

/// Silhouette-only fast path: `mask` becomes CV_8U image_height x image_width, 255 where any face
/// covers the pixel centre, 0 elsewhere. Same coverage as Rasterize() (mask == triangle_id >= 0),
/// without the depth test. `mask` is reused when it already has the right size and type.
void RasterizeSilhouette(const Camera& camera, const Eigen::MatrixX3d& V_in_world,
                         const Eigen::MatrixX3i& F, const RasterOptions& options, cv::Mat* mask);

/// Interpolates a per-vertex attribute (#V x C, C in 1..4) with the buffers' barycentrics:
/// returns CV_32FC(C), b0 * A(F(f,0)) + b1 * A(F(f,1)) + b2 * A(F(f,2)) at covered pixels, 0
/// elsewhere. `buffers` must come from Rasterize() with the same F; A may differ from the
/// rasterized positions (normals, rest-pose coordinates, colours).
cv::Mat InterpolateVertexAttribute(const RasterBuffers& buffers, const Eigen::MatrixX3i& F,
                                   const Eigen::MatrixXd& A);

}  // namespace mvcap
