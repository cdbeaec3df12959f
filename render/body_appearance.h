#pragma once
/// How the synthetic performer looks: clothing albedo per face label plus a mild fabric texture.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace mvcap {

/// Albedo table for labels = standard joint indices (deform/skeleton.h, the segment a face rides
/// with): shirt on spine/chest/upper arms, skin on neck/head/forearms/hands, trousers on
/// pelvis/thighs/shins, shoes on ankles/toes. B, G, R in [0, 1].
std::vector<Eigen::Vector3d> DefaultClothingAlbedoBgr();

struct BodyAppearance {
  /// Albedo (B, G, R in [0, 1]) indexed by face label.
  std::vector<Eigen::Vector3d> label_albedo_bgr = DefaultClothingAlbedoBgr();
  /// Albedo of faces whose label is -1 or beyond the table.
  Eigen::Vector3d default_albedo_bgr = Eigen::Vector3d(0.5, 0.5, 0.5);
  /// Relative albedo modulation of the fabric texture: albedo * (1 + amplitude * (2 n - 1)),
  /// n in [0, 1) 3D value noise of the texture coordinates. [0, 1).
  double texture_amplitude = 0.12;
  /// Feature size of the fabric texture, metres (> 0).
  double texture_scale_m = 0.025;
  uint64_t texture_seed = 11;

  /// Throws std::invalid_argument on values out of range.
  void Check() const;
  /// Albedo at a surface point with face label `label` and texture coordinate `tc` (metres,
  /// e.g. the rest-pose position so the texture moves with the body).
  Eigen::Vector3d AlbedoBgr(int label, const Eigen::Vector3d& tc) const;
};

}  // namespace mvcap
