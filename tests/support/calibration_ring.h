#pragma once
/// The synthetic calibration ring of the calibration tests and benchmarks: eight cameras on a
/// circle facing each other, a ChArUco board waved through the middle, corner observations
/// projected with Camera::Project and perturbed by seeded Gaussian noise.

#include <random>
#include <vector>

#include "calibration/board.h"
#include "calibration/camera.h"
#include "calibration/rig_calibrator.h"
#include "calibration/rigid3.h"

namespace mvcap {

/// Injected corner noise per axis, px: above the detector noise measured on rendered boards
/// (BoardDetector.CharucoCornersAccurateOnRenderedBoards: median 0.044 px, i.e. sigma ~0.04 px).
constexpr double kRingNoisePx = 0.05;

/// A 7 x 5 ChArUco board, 0.1 m squares, 0.075 m markers.
Board RingBoard();

/// Eight 800 x 600 cameras on a circle of radius 3 m at 1.6 m (+-0.2 m) height, looking at the
/// centre at 1 m, with per-camera focal length (700 +-20 px), principal point and distortion
/// jittered from `rng`.
std::vector<Camera> RingCameras(std::mt19937* rng);

/// Detections of `frames` empty frames for these cameras (no timestamps yet).
TakeDetections NoDetections(const std::vector<Camera>& cams, int frames);

/// The corners of the board at world_from_board `wfb` that camera `cam` sees, with seeded noise
/// of kRingNoisePx per axis; "board not found" from behind or edge-on, "too few corners" under 6.
BoardDetection ObserveBoard(const Board& board, const Camera& cam, const Rigid3d& wfb,
                            std::mt19937* rng);

/// `frames` board poses waved through the middle of the ring, facing random horizontal
/// directions, observed by every camera; the poses are appended to `world_from_board`.
TakeDetections Observe(const Board& board, const std::vector<Camera>& cams, int frames,
                       std::mt19937* rng, std::vector<Rigid3d>* world_from_board);

}  // namespace mvcap
