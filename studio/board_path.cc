#include "studio/board_path.h"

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
  if (!(radius_m > 0) || !(max_height_m > min_height_m) || min_height_m < 0)
    throw std::invalid_argument("BoardPathOptions: radius or heights out of range");
  if (max_tilt_deg < 0 || max_tilt_deg > 70)
    throw std::invalid_argument("BoardPathOptions: max_tilt_deg out of range");
}

std::vector<Rigid3d> MakeBoardPath(const Rig& rig, const Board& board,
                                   const BoardPathOptions& o) {
  o.Check();
  board.Check();
  if (rig.cameras.empty()) throw std::invalid_argument("MakeBoardPath: empty rig");
  std::mt19937_64 rng(o.seed);
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
  };
  const Eigen::Vector2d size = board.SizeM();
  // board_from_centred: the pattern centre is the rotation's pivot.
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
    // On the floor halfway towards the highest camera, so at least that camera and its
    // neighbours see it steeply enough to decode the markers.
    int high = 0;
    for (size_t c = 1; c < rig.cameras.size(); ++c)
      if (rig.cameras[c].CenterInWorld().z() > rig.cameras[high].CenterInWorld().z())
        high = static_cast<int>(c);
    const Eigen::Vector3d cam = rig.cameras[high].CenterInWorld();
    path.push_back(pose_from(R, Eigen::Vector3d(0.5 * cam.x(), 0.5 * cam.y(), 0.002)));
    first = 1;
  }
  const int walking = o.frames - first;
  const int num_cams = static_cast<int>(rig.cameras.size());
  for (int f = 0; f < walking; ++f) {
    const double s = (f + 0.5) / walking;  // 0..1 once around the ring
    const int cam = std::min(num_cams - 1, static_cast<int>(s * num_cams));
    const double local = s * num_cams - cam;  // 0..1 within this camera's share
    const Eigen::Vector3d cam_centre = rig.cameras[cam].CenterInWorld();
    Eigen::Vector3d radial(cam_centre.x(), cam_centre.y(), 0.0);
    radial.normalize();
    const Eigen::Vector3d tangent = Eigen::Vector3d::UnitZ().cross(radial);
    const double lateral = o.lateral_sweep_m * std::sin(2 * M_PI * local + uniform(-0.3, 0.3));
    const double height = o.min_height_m + (o.max_height_m - o.min_height_m) *
                                               (0.5 + 0.5 * std::cos(3 * M_PI * local + uniform(-0.4, 0.4)));
    const Eigen::Vector3d centre = o.radius_m * radial + lateral * tangent +
                                   Eigen::Vector3d(0, 0, height);
    Eigen::Matrix3d R = FacingRotation(cam_centre - centre);
    const double tilt = o.max_tilt_deg * M_PI / 180.0;
    R = R * Eigen::AngleAxisd(uniform(-tilt, tilt), Eigen::Vector3d::UnitX()).matrix() *
        Eigen::AngleAxisd(uniform(-tilt, tilt), Eigen::Vector3d::UnitY()).matrix() *
        Eigen::AngleAxisd(uniform(-0.35, 0.35), Eigen::Vector3d::UnitZ()).matrix();
    path.push_back(pose_from(R, centre));
  }
  return path;
}

}  // namespace mvcap
