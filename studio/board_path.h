#pragma once
/// Where the synthetic operator waves the calibration board.

#include <cstdint>
#include <vector>

#include "calibration/board.h"
#include "calibration/rig.h"

namespace mvcap {

struct BoardPathOptions {
  int frames = 64;
  /// Frame 0 lies the board flat on the floor, pattern up, halfway between the ring centre and
  /// the highest camera (the frame to pass as --floor-frame).
  bool floor_frame_first = true;
  double radius_m = 1.6;             ///< distance of the board from the ring centre
  double lateral_sweep_m = 0.8;      ///< max sideways offset, so corners reach the image edges
  double min_height_m = 0.45;        ///< board centre heights
  double max_height_m = 1.75;
  double max_tilt_deg = 30.0;        ///< random tilts about the board's own x and y axes
  uint64_t seed = 7;

  void Check() const;
};

/// world_from_board for every frame (board frame as in calibration/board.h: pattern in z = 0,
/// seen from the board's -z side). After the floor frame, the board walks once around the ring,
/// facing each camera in turn (frames split evenly over the cameras in rig order), swept sideways
/// and up and down so its corners cover each camera's image, with seeded tilts. Cameras on the
/// far side of the ring see its back.
std::vector<Rigid3d> MakeBoardPath(const Rig& rig, const Board& board,
                                   const BoardPathOptions& options);

}  // namespace mvcap
