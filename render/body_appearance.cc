#include "render/body_appearance.h"

#include <stdexcept>

#include "render/procedural.h"

namespace mvcap {

std::vector<Eigen::Vector3d> DefaultClothingAlbedoBgr() {
  const Eigen::Vector3d shirt(0.55, 0.30, 0.15);     // blue
  const Eigen::Vector3d trousers(0.16, 0.14, 0.13);  // dark grey
  const Eigen::Vector3d skin(0.45, 0.55, 0.75);
  const Eigen::Vector3d shoes(0.08, 0.08, 0.09);
  // pelvis spine chest neck head | l_shoulder l_elbow l_wrist | r_shoulder r_elbow r_wrist |
  // l_hip l_knee l_ankle l_toe | r_hip r_knee r_ankle r_toe
  return {trousers, shirt,    shirt,    skin,  skin,  shirt,    skin,     skin,  shirt, skin,
          skin,     trousers, trousers, shoes, shoes, trousers, trousers, shoes, shoes};
}

void BodyAppearance::Check() const {
  if (!(texture_amplitude >= 0 && texture_amplitude < 1))
    throw std::invalid_argument("BodyAppearance: texture_amplitude must lie in [0, 1)");
  if (!(texture_scale_m > 0))
    throw std::invalid_argument("BodyAppearance: texture_scale_m must be > 0");
}

Eigen::Vector3d BodyAppearance::AlbedoBgr(int label, const Eigen::Vector3d& tc) const {
  const Eigen::Vector3d& base = (label >= 0 && label < static_cast<int>(label_albedo_bgr.size()))
                                    ? label_albedo_bgr[label]
                                    : default_albedo_bgr;
  const double inv = 1.0 / texture_scale_m;
  const double noise = 0.7 * ValueNoise3(texture_seed, tc.x() * inv, tc.y() * inv, tc.z() * inv) +
                       0.3 * ValueNoise3(texture_seed + 1, tc.x() * inv * 4.0, tc.y() * inv * 4.0,
                                         tc.z() * inv * 4.0);
  return base * (1.0 + texture_amplitude * (2.0 * noise - 1.0));
}

}  // namespace mvcap
