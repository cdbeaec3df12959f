#pragma once
/// The embedded fixtures in testdata/: a calibration take and a performance take of the
/// synthetic studio with their ground truth, regenerated bit-for-bit by `mvcap fixtures`.

#include <cstdint>
#include <string>

#include "calibration/board.h"
#include "studio/board_path.h"
#include "studio/ring_rig.h"
#include "studio/take_writer.h"

namespace mvcap {

struct FixtureOptions {
  RingRigOptions rig = DefaultRig();
  Board board = DefaultBoard();
  BoardPathOptions board_path = DefaultBoardPath();
  int performance_frames = 60;
  double fps = 25.0;
  /// How the calibration take's videos are encoded (its fps is `fps`).
  SyntheticTakeOptions calibration_take = DefaultCalibrationTake();
  /// Write the calibration take's clean plates (background/). Off: nothing reads them (the
  /// tracking stages use the performance take's), and they cost 2.1 MB of the budget.
  bool calibration_backgrounds = false;
  double noise_sigma = 2.0;  ///< sensor noise, 8-bit grey levels
  int threads = 2;           ///< rendering threads (the output does not depend on it)
  uint64_t seed = 2026;

  void Check() const;
  /// 8 cameras, 480x360, radius 3.6 m, focal about 400 px.
  static RingRigOptions DefaultRig();
  /// 120 frames: frame 0 on the floor, 63 waved through the ring, then 7 tilted close-ups per
  /// camera (the rest of BoardPathOptions' defaults).
  static BoardPathOptions DefaultBoardPath();
  /// Grey (mono8) MJPEG at quality 90 in .mkv through capture/video_writer.h: about 16 KB per
  /// 480x360 frame, where OpenCV's colour MJPEG .avi took about 21 KB, so 120 frames fit the
  /// 30 MiB fixture budget where 80 did before (corner error median 0.075 px against 0.069 px,
  /// both with the same cornerSubPix window).
  static SyntheticTakeOptions DefaultCalibrationTake();
  /// ChArUco 5 x 7 squares of 0.2 m, markers 0.14 m, DICT_4X4_50, double-sided (back marker
  /// ids 17..33), 5 mm thick.
  static Board DefaultBoard();
};

/// Figures of a generation (seconds are wall clock).
struct FixtureReport {
  double rig_s = 0, calibration_take_s = 0, bodies_s = 0, performance_take_s = 0, total_s = 0;
  int64_t bytes = 0;
  int files = 0;
  int template_triangles = 0, scan_triangles = 0;
  std::string BriefReport() const;
};

/// Writes the fixtures into `out_dir` (layout in testdata/README.md): first into a sibling
/// temporary folder, which is renamed to out_dir at the end, replacing an existing out_dir only
/// when everything succeeded. MANIFEST.sha256 lists every file (sha256sum format). Returns false
/// with a one-line message on failure.
bool GenerateFixtures(const std::string& out_dir, const FixtureOptions& options,
                      FixtureReport* report, std::string* error);

}  // namespace mvcap
