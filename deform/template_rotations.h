#pragma once
/// Marker rotations from the moving template's own surface: each template marker's rotation
/// from the reference pose to a frame is the least-squares rotation (Kabsch about the centroid)
/// of the template vertices around it (its rings in the template's faces). For a skeleton's
/// bone template the rings lie on the marker's own bone, so this is the bone's rotation exactly;
/// for a tracked template mesh it is the surface's local rotation (de Aguiar et al. 2007, Sect.
/// 3.3, "using the Jacobian"). The result feeds GuidedDeformation::Solve's marker_rotations.

#include <Eigen/Core>
#include <vector>

namespace mvcap {

class TemplateMarkerRotations {
 public:
  struct Options {
    /// Rings of faces around the marker vertex taken until the neighbourhood holds at least
    /// min_points non-collinear points, at most max_rings.
    int min_points = 6;
    int max_rings = 3;
    /// Throws std::invalid_argument if min_points < 3 or max_rings < 1.
    void Check() const;
  };

  /// V_rest: #T x 3 template in the reference pose; F: #F x 3 template faces (indices into
  /// V_rest); markers: K template vertex indices. Returns false with one line when a marker's
  /// neighbourhood is collinear (no rotation defined: a template without faces there). Throws
  /// std::invalid_argument on indices out of range.
  bool Precompute(const Eigen::MatrixX3d& V_rest, const Eigen::MatrixX3i& F,
                  const std::vector<int>& markers, const Options& options, std::string* error);

  /// K x 4 unit quaternions (w, x, y, z) from the reference to the frame V (#T x 3, the same
  /// vertices as V_rest); w >= 0. Throws std::invalid_argument on a size mismatch or before
  /// Precompute.
  Eigen::MatrixX4d Compute(const Eigen::MatrixX3d& V) const;

 private:
  Eigen::MatrixX3d rest_;
  std::vector<std::vector<int>> neighbourhood_;  ///< per marker: template vertices
};

}  // namespace mvcap
