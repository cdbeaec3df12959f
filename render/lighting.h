#pragma once
/// Studio lighting: ambient + directional Lambert lights, and the overhead lamp that casts the
/// body's soft floor shadow.

#include <Eigen/Core>
#include <vector>

namespace mvcap {

struct DirectionalLight {
  /// Direction from the surface towards the light, world frame (normalized on use).
  Eigen::Vector3d direction_to_light_in_world = Eigen::Vector3d::UnitZ();
  double intensity = 0.5;  ///< irradiance on a surface facing the light, relative units
};

struct Lighting {
  double ambient = 0.45;  ///< irradiance reaching every surface, relative units
  std::vector<DirectionalLight> lights = {
      {Eigen::Vector3d(0.3, -0.5, 1.0), 0.5},
      {Eigen::Vector3d(-0.6, 0.4, 0.6), 0.2},
  };
  /// Grey level of an albedo-1 surface under irradiance 1 (8-bit scale).
  double exposure = 240.0;
  /// Point lamp above the stage that casts the body's shadow on the floor, world metres
  /// (its z must be above the body).
  Eigen::Vector3d shadow_lamp_in_world = Eigen::Vector3d(0.4, -0.3, 3.9);
  /// Fraction of the floor's radiance removed in the shadow's core, [0, 1].
  double shadow_strength = 0.45;
  /// Softness: Gaussian blur of the shadow on the floor, sigma in metres (> 0).
  double shadow_blur_m = 0.05;

  /// Throws std::invalid_argument on negative intensities, a zero light direction, exposure <= 0,
  /// shadow_strength outside [0, 1] or shadow_blur_m <= 0.
  void Check() const;
  /// ambient + sum_k intensity_k * max(0, n . l_k) for a unit world-frame normal n.
  double Irradiance(const Eigen::Vector3d& normal_in_world) const;
};

}  // namespace mvcap
