#include "studio/board_path.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>

namespace mvcap {
namespace {

/// Board orientation whose -z axis points along `towards` (unit), with the board's y axis
/// (down the pattern) as close to world -z as possible.
Eigen::Matrix3d FacingRotation(const Eigen::Vector3d& towards) {
  const Eigen::Vector3d z = -towards.normalized();
  Eigen::Vector3d y = -Eigen::Vector3d::UnitZ();
  y = (y - y.dot(z) * z).normalized();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

}  // namespace

void BoardPathOptions::Check() const {
  if (frames < 2) throw std::invalid_argument("BoardPathOptions: need at least 2 frames");
  if (!(floor_fraction >= 0) || floor_fraction > 1)
    throw std::invalid_argument("BoardPathOptions: floor_fraction must be in [0, 1]");
  if (!(volume_radius_m >= 0) || !(max_height_m >= min_height_m) || min_height_m < 0)
    throw std::invalid_argument("BoardPathOptions: volume radius or heights out of range");
  if (close_ups_per_camera < 0 || !(close_up_min_m > 0) || close_up_max_m < close_up_min_m ||
      !(close_up_view_fraction >= 0) || close_up_view_fraction > 1 || close_up_min_tilt_deg < 0 ||
      close_up_max_tilt_deg < close_up_min_tilt_deg || close_up_max_tilt_deg > 70)
    throw std::invalid_argument("BoardPathOptions: close-up options out of range");
  if (max_elevation_deg < 0 || max_elevation_deg > 70 || max_roll_deg < 0 || max_roll_deg > 180)
    throw std::invalid_argument("BoardPathOptions: elevation or roll out of range");
}

std::vector<Rigid3d> MakeBoardPath(const Rig& rig, const Board& board, const BoardPathOptions& o) {
  o.Check();
  board.Check();
  if (rig.cameras.empty()) throw std::invalid_argument("MakeBoardPath: empty rig");
  std::mt19937_64 rng(o.seed);
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
  };
  const Eigen::Vector2d size = board.SizeM();
  // The pattern centre is the rotation's pivot.
  const Eigen::Vector3d centre_in_board(0.5 * size.x(), 0.5 * size.y(), 0.0);
  auto pose_from = [&](const Eigen::Matrix3d& world_from_board_R, const Eigen::Vector3d& centre) {
    return Rigid3d(world_from_board_R, centre - world_from_board_R * centre_in_board);
  };

  std::vector<Rigid3d> path;
  int first = 0;
  if (o.floor_frame_first) {
    // Pattern up: board -z points to world +z; board x along world x.
    Eigen::Matrix3d R;
    R.col(0) = Eigen::Vector3d::UnitX();
    R.col(1) = -Eigen::Vector3d::UnitY();
    R.col(2) = -Eigen::Vector3d::UnitZ();
    // On the floor towards the highest camera, so that camera and its neighbours see it steeply
    // enough to decode the markers.
    int high = 0;
    for (size_t c = 1; c < rig.cameras.size(); ++c)
      if (rig.cameras[c].CenterInWorld().z() > rig.cameras[high].CenterInWorld().z())
        high = static_cast<int>(c);
    const Eigen::Vector3d cam = rig.cameras[high].CenterInWorld();
    path.push_back(pose_from(
        R, Eigen::Vector3d(o.floor_fraction * cam.x(), o.floor_fraction * cam.y(), 0.002)));
    first = 1;
  }
  const double golden = 0.5 * (3.0 - std::sqrt(5.0));  // fraction of a turn
  const double deg = M_PI / 180.0;
  const int num_close_ups = o.close_ups_per_camera * static_cast<int>(rig.cameras.size());
  if (o.frames - first - num_close_ups < 1)
    throw std::invalid_argument(
        "MakeBoardPath: frames leave no room for the wave after the close-ups");
  for (int f = 0; f < o.frames - first - num_close_ups; ++f) {
    const double heading = 2 * M_PI * std::fmod(f * golden, 1.0) + uniform(-0.2, 0.2);
    const double elevation = uniform(-o.max_elevation_deg, o.max_elevation_deg) * deg;
    const Eigen::Vector3d facing(std::cos(heading) * std::cos(elevation),
                                 std::sin(heading) * std::cos(elevation), std::sin(elevation));
    const double r = o.volume_radius_m * std::sqrt(uniform(0, 1));
    const double a = uniform(-M_PI, M_PI);
    const Eigen::Vector3d centre(r * std::cos(a), r * std::sin(a),
                                 uniform(o.min_height_m, o.max_height_m));
    const Eigen::Matrix3d R =
        FacingRotation(facing) *
        Eigen::AngleAxisd(uniform(-o.max_roll_deg, o.max_roll_deg) * deg, Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
    path.push_back(pose_from(R, centre));
  }
  for (int j = 0; j < o.close_ups_per_camera; ++j)
    for (const Camera& cam : rig.cameras) {
      const double half_w = 0.5 * o.close_up_view_fraction * cam.image_width;
      const double half_h = 0.5 * o.close_up_view_fraction * cam.image_height;
      // One draw per statement, y first (the order gcc evaluated the two draws in as
      // arguments, which C++ leaves open), so every compiler makes the same path.
      const double dy = uniform(-half_h, half_h);
      const double dx = uniform(-half_w, half_w);
      const Eigen::Vector2d px(cam.cx() + dx, cam.cy() + dy);
      const Eigen::Vector3d ray = cam.RayInWorld(px);
      const Eigen::Vector3d centre =
          cam.CenterInWorld() + uniform(o.close_up_min_m, o.close_up_max_m) * ray;
      // Facing the camera, rolled, then tilted about a random axis in the board plane.
      const double axis_angle = uniform(-M_PI, M_PI);
      const double tilt = uniform(o.close_up_min_tilt_deg, o.close_up_max_tilt_deg) * deg;
      const Eigen::Matrix3d facing = FacingRotation(-ray);
      const Eigen::Vector3d axis =
          facing * Eigen::Vector3d(std::cos(axis_angle), std::sin(axis_angle), 0);
      const Eigen::Matrix3d R = Eigen::AngleAxisd(tilt, axis).toRotationMatrix() * facing *
                                Eigen::AngleAxisd(uniform(-o.max_roll_deg, o.max_roll_deg) * deg,
                                                  Eigen::Vector3d::UnitZ())
                                    .toRotationMatrix();
      path.push_back(pose_from(R, centre));
    }
  return path;
}

}  // namespace mvcap
