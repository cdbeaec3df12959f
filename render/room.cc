#include "render/room.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "render/procedural.h"

namespace mvcap {
namespace {

double SmoothStep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

Eigen::Vector3d FloorAlbedo(const Room& room, double x, double y) {
  constexpr double kPlankWidth = 0.16, kPlankLength = 1.4, kSeam = 0.004;
  const uint64_t seed = room.texture_seed;
  const double row_f = std::floor(y / kPlankWidth);
  const int64_t row = static_cast<int64_t>(row_f);
  const double offset = HashToUnit(HashCombine(seed, row, 101)) * kPlankLength;
  const double xs = x + offset;
  const double col_f = std::floor(xs / kPlankLength);
  const int64_t col = static_cast<int64_t>(col_f);
  const double y_local = y - row_f * kPlankWidth;
  const double x_local = xs - col_f * kPlankLength;
  const uint64_t plank = HashCombine(seed, row, col, 202);
  const double tone = 0.8 + 0.4 * HashToUnit(plank);
  const double grain =
      1.0 + 0.16 * (ValueNoise2(seed + 1, x_local * 2.5 + col * 13.0, y_local * 70.0) - 0.5) +
      0.06 * (ValueNoise2(seed + 2, x * 0.7, y * 0.7) - 0.5);
  const double edge = std::min({y_local, kPlankWidth - y_local, x_local, kPlankLength - x_local});
  const double seam = 1.0 - 0.35 * (1.0 - SmoothStep(0.0, kSeam, edge));
  const Eigen::Vector3d base(0.30, 0.44, 0.60);  // B, G, R: light oak
  return base * (tone * grain * seam);
}

Eigen::Vector3d WallAlbedo(const Room& room, int wall, double s, double z) {
  const uint64_t seed = room.texture_seed + 17 * (wall + 1);
  static const double kTint[4][3] = {
      {0.78, 0.80, 0.81}, {0.76, 0.79, 0.80}, {0.80, 0.80, 0.78}, {0.77, 0.78, 0.80}};
  Eigen::Vector3d albedo(kTint[wall][0], kTint[wall][1], kTint[wall][2]);
  if (z < 0.12) return Eigen::Vector3d(0.45, 0.46, 0.47) * (1.0 - 0.2 * SmoothStep(0.11, 0.12, z));
  double f = 1.0 + 0.06 * (ValueNoise2(seed, s * 1.3, z * 1.3) - 0.5) +
             0.03 * (ValueNoise2(seed + 3, s * 9.0, z * 9.0) - 0.5);
  for (int k = 0; k < 3; ++k) {
    const double centre = -3.0 + 3.0 * k + 0.8 * (HashToUnit(HashCombine(seed, k, 1)) - 0.5);
    const double half_w = 0.45 + 0.35 * HashToUnit(HashCombine(seed, k, 2));
    const double z0 = 0.8 + 0.6 * HashToUnit(HashCombine(seed, k, 3));
    const double z1 = z0 + 0.6 + 0.8 * HashToUnit(HashCombine(seed, k, 4));
    const double contrast = (HashToUnit(HashCombine(seed, k, 5)) < 0.5 ? -1.0 : 1.0) *
                            (0.05 + 0.05 * HashToUnit(HashCombine(seed, k, 6)));
    const double inside = SmoothStep(-0.01, 0.01, half_w - std::abs(s - centre)) *
                          SmoothStep(-0.01, 0.01, std::min(z - z0, z1 - z));
    f *= 1.0 + contrast * inside;
  }
  return albedo * f;
}

}  // namespace

void Room::Check() const {
  if (!(size_x_m > 0) || !(size_y_m > 0) || !(height_m > 0) || !std::isfinite(size_x_m) ||
      !std::isfinite(size_y_m) || !std::isfinite(height_m))
    throw std::invalid_argument("Room: sizes must be positive and finite");
}

bool Room::Contains(const Eigen::Vector3d& x) const {
  return std::abs(x.x()) < 0.5 * size_x_m && std::abs(x.y()) < 0.5 * size_y_m && x.z() > 0 &&
         x.z() < height_m;
}

RoomHit IntersectRoom(const Room& room, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  RoomHit hit;
  if (!room.Contains(o) || !(d.norm() > 0)) return hit;
  double best = std::numeric_limits<double>::infinity();
  auto consider = [&](double t, RoomSurface s, const Eigen::Vector3d& n) {
    if (t > 0 && t < best) {
      best = t;
      hit.surface = s;
      hit.normal_in_world = n;
    }
  };
  const double hx = 0.5 * room.size_x_m, hy = 0.5 * room.size_y_m;
  if (d.z() < 0) consider(-o.z() / d.z(), RoomSurface::kFloor, Eigen::Vector3d::UnitZ());
  if (d.z() > 0)
    consider((room.height_m - o.z()) / d.z(), RoomSurface::kCeiling, -Eigen::Vector3d::UnitZ());
  if (d.x() < 0)
    consider((-hx - o.x()) / d.x(), RoomSurface::kWallMinusX, Eigen::Vector3d::UnitX());
  if (d.x() > 0) consider((hx - o.x()) / d.x(), RoomSurface::kWallPlusX, -Eigen::Vector3d::UnitX());
  if (d.y() < 0)
    consider((-hy - o.y()) / d.y(), RoomSurface::kWallMinusY, Eigen::Vector3d::UnitY());
  if (d.y() > 0) consider((hy - o.y()) / d.y(), RoomSurface::kWallPlusY, -Eigen::Vector3d::UnitY());
  if (hit.surface == RoomSurface::kNone) return hit;
  hit.t = best;
  hit.x_in_world = o + best * d;
  if (hit.surface == RoomSurface::kFloor) hit.x_in_world.z() = 0.0;  // exact floor contact
  return hit;
}

Eigen::Vector3d RoomAlbedoBgr(const Room& room, const RoomHit& hit) {
  const Eigen::Vector3d& x = hit.x_in_world;
  switch (hit.surface) {
    case RoomSurface::kFloor:
      return FloorAlbedo(room, x.x(), x.y());
    case RoomSurface::kWallMinusX:
      return WallAlbedo(room, 0, x.y(), x.z());
    case RoomSurface::kWallPlusX:
      return WallAlbedo(room, 1, -x.y(), x.z());
    case RoomSurface::kWallMinusY:
      return WallAlbedo(room, 2, -x.x(), x.z());
    case RoomSurface::kWallPlusY:
      return WallAlbedo(room, 3, x.x(), x.z());
    case RoomSurface::kCeiling:
      return Eigen::Vector3d(0.82, 0.83, 0.83);
    case RoomSurface::kNone:
      break;
  }
  return Eigen::Vector3d::Zero();
}

}  // namespace mvcap
