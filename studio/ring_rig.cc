#include "studio/ring_rig.h"

#include <cmath>
#include <random>
#include <stdexcept>

namespace mvcap {

void RingRigOptions::Check() const {
  if (num_cameras < 2) throw std::invalid_argument("RingRigOptions: need at least 2 cameras");
  if (image_width <= 0 || image_height <= 0)
    throw std::invalid_argument("RingRigOptions: image size must be positive");
  if (!(radius_m > 0) || !(focal_px > 0) || focal_spread < 0 || focal_spread >= 0.5)
    throw std::invalid_argument("RingRigOptions: radius, focal length or spread out of range");
  if (max_k1 < 0 || max_k1 > 0.5)
    throw std::invalid_argument("RingRigOptions: max_k1 out of range");
}

Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               double roll_rad) {
  const Eigen::Vector3d z = (target_in_world - center_in_world).normalized();  // forward
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());  // right = forward x up
  if (x.norm() < 1e-9) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);  // down
  Eigen::Matrix3d world_from_cam_R;
  world_from_cam_R.col(0) = x;
  world_from_cam_R.col(1) = y;
  world_from_cam_R.col(2) = z;
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).matrix();
  const Eigen::Matrix3d cam_from_world_R = roll.transpose() * world_from_cam_R.transpose();
  return Rigid3d(cam_from_world_R, -cam_from_world_R * center_in_world);
}

Rig MakeRingRig(const RingRigOptions& o) {
  o.Check();
  // std::mt19937_64 is specified by the standard, so the sequence is the same everywhere; the
  // distributions are not, so uniform values are derived by hand.
  std::mt19937_64 rng(o.seed);
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
  };
  Rig rig;
  for (int i = 0; i < o.num_cameras; ++i) {
    Camera cam;
    char name[16];
    std::snprintf(name, sizeof(name), "cam%02d", i);
    cam.name = name;
    cam.image_width = o.image_width;
    cam.image_height = o.image_height;
    const double f = o.focal_px * uniform(1 - o.focal_spread, 1 + o.focal_spread);
    const double aspect = uniform(0.998, 1.002);
    cam.K << f, 0,
        0.5 * (o.image_width - 1) + uniform(-o.principal_offset_px, o.principal_offset_px), 0,
        f * aspect,
        0.5 * (o.image_height - 1) + uniform(-o.principal_offset_px, o.principal_offset_px), 0, 0,
        1;
    cam.dist = {-uniform(0.3 * o.max_k1, o.max_k1), uniform(0.0, 0.4 * o.max_k1),
                uniform(-5e-4, 5e-4), uniform(-5e-4, 5e-4), uniform(-0.02, 0.0)};
    const double azimuth = 2 * M_PI * i / o.num_cameras + uniform(-0.05, 0.05);
    const double height =
        (i % 2 == 0) ? o.min_height_m + uniform(0, 0.2) : o.max_height_m - uniform(0, 0.2);
    // cam00 stands on +y; azimuth measured from +y towards -x (counter-clockwise from above).
    const Eigen::Vector3d center(-o.radius_m * std::sin(azimuth), o.radius_m * std::cos(azimuth),
                                 height);
    // One draw per statement, y first (the order gcc evaluated them in as arguments, which C++
    // leaves open), so every compiler makes the same rig.
    const double target_y = uniform(-0.1, 0.1);
    const double target_x = uniform(-0.1, 0.1);
    const Eigen::Vector3d target(target_x, target_y, o.look_at_height_m);
    cam.cam_from_world = LookAt(center, target, uniform(-0.03, 0.03));
    cam.Check();
    rig.cameras.push_back(cam);
  }
  return rig;
}

}  // namespace mvcap
