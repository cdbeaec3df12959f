#pragma once
/// The synthetic studio's room: an axis-aligned box around the world origin with a procedurally
/// textured floor (wooden planks) and walls (plaster with a few low-contrast panels).

#include <Eigen/Core>
#include <cstdint>

namespace mvcap {

/// Box [-size_x_m/2, size_x_m/2] x [-size_y_m/2, size_y_m/2] x [0, height_m], world metres; the
/// floor is z = 0 (docs/conventions.md).
struct Room {
  double size_x_m = 10.0;
  double size_y_m = 10.0;
  double height_m = 4.0;
  uint64_t texture_seed = 7;  ///< seeds the plank tones, grain and wall panels

  /// Throws std::invalid_argument unless all sizes are positive and finite.
  void Check() const;
  /// True when a world point lies strictly inside the box.
  bool Contains(const Eigen::Vector3d& x_in_world) const;
};

enum class RoomSurface : int {
  kNone = 0,
  kFloor,
  kCeiling,
  kWallMinusX,
  kWallPlusX,
  kWallMinusY,
  kWallPlusY
};

struct RoomHit {
  RoomSurface surface = RoomSurface::kNone;
  double t = 0;  ///< ray parameter, metres (direction is unit)
  Eigen::Vector3d x_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::Zero();  ///< unit, pointing into the room
};

/// Where a ray from `origin_in_world` (inside the room) along the unit `direction_in_world`
/// leaves the box: the nearest of floor, ceiling and walls. kNone for a zero direction or an
/// origin outside the box.
RoomHit IntersectRoom(const Room& room, const Eigen::Vector3d& origin_in_world,
                      const Eigen::Vector3d& direction_in_world);

/// Diffuse albedo (B, G, R in [0, 1]) at a hit point: floor planks 0.16 m x 1.4 m running along
/// x with per-plank tone, grain and darker seams; walls off-white with slow blotches, a grey
/// baseboard (z < 0.12 m) and three slightly lighter or darker panels per wall; plain ceiling.
/// Deterministic function of (room, hit point).
Eigen::Vector3d RoomAlbedoBgr(const Room& room, const RoomHit& hit);

}  // namespace mvcap
