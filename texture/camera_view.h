#pragma once
/// One camera in one frame, prepared for sampling surface colours: the mesh's depth in the
/// camera (render/rasterizer.h), the distance of every pixel to the silhouette's boundary, the
/// projected vertices and how frontally each vertex is seen.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core/mat.hpp>

#include "calibration/camera.h"
#include "render/rasterizer.h"

namespace mvcap {

/// How a camera's pixel is weighted when it colours a surface point (Carranza et al. 2003).
struct ViewWeightOptions {
  /// A point is visible when its depth in the camera is at most the z-buffer's + this (metres).
  double depth_tolerance_m = 0.01;
  /// Weights ramp linearly from 0 at 1.5 px inside the silhouette's boundary (the bilinear
  /// lookup reads one pixel around the sample) to 1 this many pixels further in, so the
  /// background never bleeds in (pixels outside weigh 0).
  double boundary_falloff_px = 4.0;
  /// Viewing-angle weight cos(angle)^angle_exponent, angle between the surface normal and the
  /// direction to the camera; views with cos below min_cos are dropped (grazing).
  double angle_exponent = 2.0;
  double min_cos = 0.15;
  /// Resolution weight (f / z / reference)^resolution_exponent: pixels per metre on the surface
  /// relative to `reference_px_per_m` (the sharper camera wins); 0 disables.
  double resolution_exponent = 1.0;
  double reference_px_per_m = 200.0;

  /// Throws std::invalid_argument on a value out of range.
  void Check() const;
};

/// Per-channel colour correction of one camera, applied to its pixels: out = gain * in + offset
/// (BGR, grey levels).
struct ColourCorrection {
  Eigen::Vector3f gain = Eigen::Vector3f::Ones();
  Eigen::Vector3f offset = Eigen::Vector3f::Zero();
};

struct CameraView {
  const Camera* camera = nullptr;
  cv::Mat image;         ///< CV_8UC3 BGR, the camera's frame
  RasterBuffers raster;  ///< the mesh rasterized into the camera (depth, triangle ids)
  /// CV_32F distance (px) to the nearest pixel outside silhouette ∩ mesh coverage, or on an
  /// occlusion edge (a depth step over 5 cm between neighbouring pixels).
  cv::Mat boundary_px;
  Eigen::MatrixX2f px;       ///< #V x 2 projected vertices (NaN when behind the camera)
  Eigen::VectorXf z;         ///< #V z_in_cam, metres
  Eigen::VectorXf cos;       ///< #V cos between vertex normal and the direction to the camera
  Eigen::VectorXf px_per_m;  ///< #V focal length / z: pixels per metre on a frontal surface
  ColourCorrection correction;
};

/// Prepares a view. `silhouette` is the camera's image silhouette (CV_8U, nonzero inside) or
/// empty to use the mesh's own coverage only; `N` are #V x 3 unit vertex normals. Throws
/// std::invalid_argument when the image or silhouette size differs from the camera's.
void PrepareView(const Camera& camera, const cv::Mat& image, const cv::Mat& silhouette,
                 const Eigen::MatrixX3d& V, const Eigen::MatrixX3i& F, const Eigen::MatrixX3d& N,
                 CameraView* view);

/// What a view sees of a surface point.
enum class Sight { kHidden, kOutsideSilhouette, kSeen };

/// Face f's corners as one view sees them (projection, depth, cosine, resolution), gathered once
/// to sample many points of the face (its texels).
struct FaceInView {
  float x[3], y[3], z[3], cos[3], px_per_m[3];
};
void GatherFace(const CameraView& view, const Eigen::MatrixX3i& F, int f, FaceInView* face);

/// The weight SampleFace gives the point at barycentrics (1 - b1 - b2, b1, b2) of a gathered
/// face, and the pixel (x_px, y_px) it would read, without reading it: `weight` > 0 only when
/// kSeen (then x_px, y_px are set).
inline Sight FaceSight(const CameraView& view, const FaceInView& face, float b1, float b2,
                       const ViewWeightOptions& options, float* weight, float* x_px, float* y_px);

/// SampleView at barycentrics (1 - b1 - b2, b1, b2) of a gathered face.
inline Sight SampleFace(const CameraView& view, const FaceInView& face, float b1, float b2,
                        const ViewWeightOptions& options, float* weight, Eigen::Vector3f* bgr);

/// Samples the surface point of face `f` at barycentrics (1 - b1 - b2, b1, b2): its colour
/// (bilinear, corrected, BGR) and weight (> 0 only when kSeen). Hidden: behind the camera,
/// outside the image, back-facing or grazing, or behind the z-buffer.
Sight SampleView(const CameraView& view, const Eigen::MatrixX3i& F, int f, float b1, float b2,
                 const ViewWeightOptions& options, float* weight, Eigen::Vector3f* bgr);

/// False when SampleView returns kHidden for every point of face `f`: its three corners all face
/// away or graze (cos <= min_cos) or all lie behind the camera (both are interpolated linearly,
/// so no point inside exceeds its corners). Cheap: a per-face test before sampling its texels.
bool FaceMayBeSeen(const CameraView& view, const Eigen::MatrixX3i& F, int f,
                   const ViewWeightOptions& options);

/// Bilinear BGR lookup of a CV_8UC3 image at pixel coordinates (x, y) (clamped to the image).
inline Eigen::Vector3f Bilinear(const cv::Mat& image, float x, float y);

// Inline definitions: these run once per texel and camera, so they are inlined into the loops
// over texels.

inline Eigen::Vector3f Bilinear(const cv::Mat& image, float x, float y) {
  x = std::min(std::max(x, 0.0f), static_cast<float>(image.cols - 1));
  y = std::min(std::max(y, 0.0f), static_cast<float>(image.rows - 1));
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = x - x0, fy = y - y0;
  const uint8_t* row0 = image.ptr<uint8_t>(y0);
  const uint8_t* row1 = image.ptr<uint8_t>(y1);
  const uint8_t *a = row0 + 3 * x0, *b = row0 + 3 * x1, *c = row1 + 3 * x0, *d = row1 + 3 * x1;
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k)
    out[k] = (1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]);
  return out;
}

inline Sight FaceSight(const CameraView& view, const FaceInView& face, float b1, float b2,
                       const ViewWeightOptions& o, float* weight, float* x_px, float* y_px) {
  *weight = 0;
  const float b0 = 1 - b1 - b2;
  auto at = [&](const float* corners) {
    return b0 * corners[0] + b1 * corners[1] + b2 * corners[2];
  };
  const float c = at(face.cos);
  if (!(c > o.min_cos)) return Sight::kHidden;
  const float z = at(face.z), x = at(face.x), y = at(face.y);
  const int cols = view.image.cols, rows = view.image.rows;
  if (!(z > 0) || !(x >= -0.5f && y >= -0.5f && x < cols - 0.5f && y < rows - 0.5f))
    return Sight::kHidden;
  const int col = std::min(static_cast<int>(x + 0.5f), cols - 1);
  const int row = std::min(static_cast<int>(y + 0.5f), rows - 1);
  if (z > view.raster.depth.ptr<float>(row)[col] + o.depth_tolerance_m) return Sight::kHidden;
  // The bilinear footprint reaches one pixel out: samples start counting 1.5 px inside.
  const float boundary = view.boundary_px.ptr<float>(row)[col] - 1.5f;
  if (boundary <= 0) return Sight::kOutsideSilhouette;
  const float ppm = at(face.px_per_m);
  const float angle_w =
      o.angle_exponent == 2.0 ? c * c : std::pow(c, static_cast<float>(o.angle_exponent));
  const float ppm_ratio = ppm / static_cast<float>(o.reference_px_per_m);
  const float res_w = o.resolution_exponent == 1.0 ? ppm_ratio
                      : o.resolution_exponent > 0
                          ? std::pow(ppm_ratio, static_cast<float>(o.resolution_exponent))
                          : 1.0f;
  *weight = angle_w * std::min(1.0f, boundary / static_cast<float>(o.boundary_falloff_px)) * res_w;
  *x_px = x, *y_px = y;
  return Sight::kSeen;
}

inline Sight SampleFace(const CameraView& view, const FaceInView& face, float b1, float b2,
                        const ViewWeightOptions& o, float* weight, Eigen::Vector3f* bgr) {
  float x, y;
  const Sight sight = FaceSight(view, face, b1, b2, o, weight, &x, &y);
  if (sight != Sight::kSeen) return sight;
  const Eigen::Vector3f raw = Bilinear(view.image, x, y);
  *bgr = view.correction.gain.cwiseProduct(raw) + view.correction.offset;
  return Sight::kSeen;
}

}  // namespace mvcap
