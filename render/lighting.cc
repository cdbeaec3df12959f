#include "render/lighting.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mvcap {

void Lighting::Check() const {
  if (!(ambient >= 0)) throw std::invalid_argument("Lighting: ambient must be >= 0");
  for (const DirectionalLight& l : lights) {
    if (!(l.intensity >= 0)) throw std::invalid_argument("Lighting: light intensity must be >= 0");
    if (!(l.direction_to_light_in_world.norm() > 0))
      throw std::invalid_argument("Lighting: light direction must be non-zero");
  }
  if (!(exposure > 0)) throw std::invalid_argument("Lighting: exposure must be > 0");
  if (!(shadow_strength >= 0 && shadow_strength <= 1))
    throw std::invalid_argument("Lighting: shadow_strength must lie in [0, 1]");
  if (!(shadow_blur_m > 0)) throw std::invalid_argument("Lighting: shadow_blur_m must be > 0");
  if (!shadow_lamp_in_world.allFinite())
    throw std::invalid_argument("Lighting: shadow_lamp_in_world must be finite");
}

double Lighting::Irradiance(const Eigen::Vector3d& normal_in_world) const {
  double e = ambient;
  for (const DirectionalLight& l : lights)
    e += l.intensity *
         std::max(0.0, normal_in_world.dot(l.direction_to_light_in_world.normalized()));
  return e;
}

}  // namespace mvcap
