#pragma once
/// One camera in one frame, prepared for sampling surface colours: the mesh's depth in the
/// camera (render/rasterizer.h), the distance of every pixel to the silhouette's boundary, the
/// projected vertices and how frontally each vertex is seen.

#include <Eigen/Core>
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

/// SampleView at barycentrics (1 - b1 - b2, b1, b2) of a gathered face.
Sight SampleFace(const CameraView& view, const FaceInView& face, float b1, float b2,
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
Eigen::Vector3f Bilinear(const cv::Mat& image, float x, float y);

}  // namespace mvcap
