#include "tests/support/calibration_ring.h"

#include <cmath>

namespace mvcap {

Board RingBoard() {
  Board b;
  b.type = "charuco";
  b.squares_x = 7;
  b.squares_y = 5;
  b.square_size = 0.1;
  b.marker_size = 0.075;
  return b;
}

// Eight cameras on a circle of radius 3 m at 1.6 m height, looking at the centre at 1 m.
std::vector<Camera> RingCameras(std::mt19937* rng) {
  std::vector<Camera> cams;
  std::uniform_real_distribution<double> jitter(-1, 1);
  for (int i = 0; i < 8; ++i) {
    const double a = 2 * M_PI * i / 8;
    const Eigen::Vector3d centre(3 * std::cos(a), 3 * std::sin(a), 1.6 + 0.2 * jitter(*rng));
    // One draw per statement, y first: the order gcc evaluated them in as arguments (which C++
    // leaves open), so every compiler builds the scene the tests' figures were measured on.
    const double target_y = 0.1 * jitter(*rng);
    const double target_x = 0.1 * jitter(*rng);
    const Eigen::Vector3d target(target_x, target_y, 1.0);
    const Eigen::Vector3d z = (target - centre).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;  // cam_from_world rows are the camera axes in the world
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    Camera c;
    c.name = "cam0" + std::to_string(i);
    c.image_width = 800;
    c.image_height = 600;
    c.K << 700 + 20 * jitter(*rng), 0, 400 + 5 * jitter(*rng), 0, 0, 599.5 + 5 * jitter(*rng), 0, 0,
        1;
    c.K(1, 1) = c.K(0, 0) * (1 + 0.002 * jitter(*rng));
    c.K(1, 2) = 300 + 5 * jitter(*rng);
    c.dist = {-0.12 + 0.02 * jitter(*rng), 0.03, 0.0005 * jitter(*rng), 0.0005 * jitter(*rng), 0.0};
    c.cam_from_world = Rigid3d(R, -R * centre);
    cams.push_back(c);
  }
  return cams;
}

// Detections of `frames` empty frames for these cameras (no timestamps yet).
TakeDetections NoDetections(const std::vector<Camera>& cams, int frames) {
  TakeDetections det;
  det.num_frames = frames;
  for (const Camera& c : cams) {
    det.camera_names.push_back(c.name);
    det.image_widths.push_back(c.image_width);
    det.image_heights.push_back(c.image_height);
    det.per_camera.emplace_back(frames);
    det.timestamps_ns.emplace_back();
  }
  return det;
}

// The corners of the board at world_from_board that camera `cam` sees, with seeded noise of
// kRingNoisePx per axis; "board not found" from behind or edge-on, "too few corners" under 6.
BoardDetection ObserveBoard(const Board& board, const Camera& cam, const Rigid3d& wfb,
                            std::mt19937* rng) {
  std::normal_distribution<double> noise(0, kRingNoisePx);
  BoardDetection d;
  const Eigen::Vector3d centre_cam = (cam.cam_from_world * wfb).Inverse().translation;
  if (centre_cam.z() > -0.3) {
    d.rejected = "board not found";
    return d;
  }
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  for (int k = 0; k < corners.rows(); ++k) {
    const auto px = cam.Project(wfb * Eigen::Vector3d(corners.row(k).transpose()));
    if (!px || !cam.InImage(*px)) continue;
    d.ids.push_back(k);
    const double noise_y = noise(*rng);  // y first, as above
    const double noise_x = noise(*rng);
    d.corners_px.push_back(*px + Eigen::Vector2d(noise_x, noise_y));
  }
  if (d.ids.size() < 6) {
    d.ids.clear();
    d.corners_px.clear();
    d.rejected = "too few corners";
  }
  return d;
}

// Board poses waved through the middle of the ring, facing random horizontal directions.
TakeDetections Observe(const Board& board, const std::vector<Camera>& cams, int frames,
                       std::mt19937* rng, std::vector<Rigid3d>* world_from_board) {
  std::uniform_real_distribution<double> u(-1, 1);
  TakeDetections det = NoDetections(cams, frames);
  const Eigen::Vector3d centre_in_board(board.SizeM().x() / 2, board.SizeM().y() / 2, 0);
  for (int f = 0; f < frames; ++f) {
    // Board normal (its -z, the printed side) horizontal-ish towards a random heading.
    const double heading = M_PI * u(*rng);
    const double tilt = 0.8 * u(*rng);
    const Eigen::Vector3d facing(std::cos(heading) * std::cos(tilt),
                                 std::sin(heading) * std::cos(tilt), std::sin(tilt));
    const Eigen::Vector3d bz = -facing;
    Eigen::Vector3d bx = Eigen::Vector3d::UnitZ().cross(bz).normalized();
    const double roll = 0.8 * u(*rng);
    bx = Eigen::AngleAxisd(roll, bz) * bx;
    const Eigen::Vector3d by = bz.cross(bx);
    Eigen::Matrix3d R;
    R.col(0) = bx;
    R.col(1) = by;
    R.col(2) = bz;
    // One draw per statement, z first (the order gcc gave the constructor's three arguments,
    // which C++ leaves open: clang drew x first and built other scenes).
    const double z = 1.1 + 0.6 * u(*rng);
    const double y = 1.5 * u(*rng);
    const double x = 1.5 * u(*rng);
    const Eigen::Vector3d pos(x, y, z);
    const Rigid3d wfb(R, pos - R * centre_in_board);
    world_from_board->push_back(wfb);
    for (size_t c = 0; c < cams.size(); ++c) {
      det.per_camera[c][f] = ObserveBoard(board, cams[c], wfb, rng);
    }
  }
  return det;
}

}  // namespace mvcap
