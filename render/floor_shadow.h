#pragma once
/// The soft shadow a mesh casts on the floor (z = 0) from a point lamp above it.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace mvcap {

/// A shadow map on a floor grid: the mesh's silhouette seen from the lamp (a pinhole looking
/// straight down, so its image is the shadow's outline on the floor), Gaussian-blurred (scalar
/// code, deterministic on any machine).
class FloorShadow {
 public:
  /// Empty shadow (At() returns 0 everywhere).
  FloorShadow() = default;
  /// @param V_in_world  #V x 3 mesh vertices, world metres, all below the lamp.
  /// @param F           #F x 3 faces.
  /// @param lamp_in_world point light, world metres, z > 0.
  /// @param blur_m      Gaussian sigma of the penumbra on the floor, metres (> 0).
  /// @param cell_m      grid resolution on the floor, metres (> 0); the grid covers the shadow's
  ///                    bounding box plus 4 sigma and is capped at 4096 x 4096 cells.
  /// Faces with a vertex within 1 cm below the lamp or above it are ignored.
  FloorShadow(const Eigen::MatrixX3d& V_in_world, const Eigen::MatrixX3i& F,
              const Eigen::Vector3d& lamp_in_world, double blur_m, double cell_m = 0.01);
  /// Shadow amount in [0, 1] at floor point (x, y) (1 = full shadow), bilinear in the grid; 0
  /// outside it.
  double At(double x_m, double y_m) const;
  /// Floor bounding box of the non-zero shadow: min_x, min_y, max_x, max_y (metres); an empty
  /// shadow gives an inverted box.
  Eigen::Vector4d BoundsM() const;
  /// The blurred map, CV_32F, row 0 at max y (rows run towards -y, columns towards +x).
  const cv::Mat& Map() const { return map_; }

 private:
  cv::Mat map_;
  double x0_m_ = 0, y1_m_ = 0, cell_m_ = 1;
};

}  // namespace mvcap
