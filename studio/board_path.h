#pragma once
/// Where the synthetic operator waves the calibration board.

#include <cstdint>
#include <vector>

#include "calibration/board.h"
#include "calibration/rig.h"

namespace mvcap {

struct BoardPathOptions {
  int frames = 80;
  /// Frame 0 lies the board flat on the floor, pattern up, part of the way from the ring centre
  /// to the highest camera (the frame to pass as --floor-frame).
  bool floor_frame_first = true;
  double floor_fraction = 0.45;  ///< of the horizontal way from the ring centre to that camera
  /// The board centre is drawn uniformly in a disc of this radius (m) about the ring's axis...
  double volume_radius_m = 1.4;
  /// ...at a height uniform in [min_height_m, max_height_m].
  double min_height_m = 0.5;
  double max_height_m = 1.9;
  /// The printed side faces a horizontal heading that turns by the golden angle every frame (so
  /// every camera is faced in turn), tilted up or down by up to max_elevation_deg and rolled
  /// about its normal by up to max_roll_deg.
  double max_elevation_deg = 35.0;
  double max_roll_deg = 30.0;
  /// After the wave, the operator holds the board up close to each camera in turn, tilted, at
  /// spread positions in its view (as for a per-camera intrinsic calibration): this many frames
  /// per camera (counted in `frames`), the board centre close_up_min_m..close_up_max_m from the
  /// camera on a ray through a random point of the central close_up_view_fraction of the image,
  /// tilted away from facing the camera by close_up_min_tilt_deg..close_up_max_tilt_deg about a
  /// random axis in its plane. Tilted close views separate the principal point from the
  /// camera's rotation, which views from across the ring barely do.
  int close_ups_per_camera = 6;
  double close_up_min_m = 1.4;
  double close_up_max_m = 2.2;
  double close_up_view_fraction = 0.7;
  double close_up_min_tilt_deg = 25.0;
  double close_up_max_tilt_deg = 50.0;
  uint64_t seed = 7;

  void Check() const;
};

/// world_from_board for every frame (board frame as in calibration/board.h: pattern in z = 0,
/// seen from the board's -z side). After the floor frame, the operator waves the board through
/// the middle of the ring, turning it so that the cameras on one side see its front and those on
/// the other side its back (a double-sided board is seen by both; a single-sided one only by the
/// first). Seeded and deterministic.
std::vector<Rigid3d> MakeBoardPath(const Rig& rig, const Board& board,
                                   const BoardPathOptions& options);

}  // namespace mvcap
