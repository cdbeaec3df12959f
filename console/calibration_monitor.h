#pragma once
/// Live calibration feedback while the board is waved: the newest frame of every live camera is
/// run through the calibration module's board detector (calibration/board_detector.h) as fast as
/// a budget allows (frames in between are skipped, never queued), and per camera the image cells
/// that have seen corners (with the most oblique view of the board seen there), the accepted
/// frames, and per camera pair the framesets in which both saw the board are counted. Then the
/// page can run `mvcap calibrate` in-process on the calibration take and show its report.

#include <atomic>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "calibration/board.h"
#include "console/console_server.h"
#include "console/live_session.h"

namespace mvcap {

struct CalibrationMonitorOptions {
  int grid_cols = 8, grid_rows = 6;  ///< coverage cells across / down each image
  int cycle_ms = 250;                ///< at most one detection round (all cameras) per cycle, ms
  /// Two cameras' accepted frames are one frameset when their frame ids differ by at most this.
  int frameset_tolerance = 1;
  void Check() const;
};

class CalibrationMonitor {
 public:
  /// Starts detecting on `live`'s cameras (must outlive the monitor). `take_dir` is the take
  /// `calibrate` runs on, `out_dir` where it writes rig.yaml and report.json.
  CalibrationMonitor(LiveSession* live, const Board& board, const std::string& board_path,
                     const std::string& take_dir, const std::string& out_dir, StageRunner run_stage,
                     const CalibrationMonitorOptions& options = {});
  ~CalibrationMonitor();

  /// {"cameras": [{name, processed, accepted, cells: [rows x cols corner counts], tilt_deg: [rows
  /// x cols, most oblique board view seen, -1 where none], covered: share of cells with corners}],
  /// "pairs": [{a, b, co_observations}], "grid": {cols, rows}, "calibration": {state: idle |
  /// running | done | failed, error, report (report.json when done)}}.
  nlohmann::json Status() const;

  /// Runs `mvcap calibrate` on the take in a background thread. False (with a message) when one
  /// is running or there is no take or stage runner.
  bool RunCalibration(std::string* error);

 private:
  void Loop();
  void DetectRound();

  struct CameraCoverage {
    int64_t last_id = -1;
    int processed = 0, accepted = 0;
    std::vector<int> cells;
    std::vector<double> tilt_deg;
  };

  LiveSession* live_;
  Board board_;
  std::string board_path_, take_dir_, out_dir_;
  StageRunner run_stage_;
  CalibrationMonitorOptions options_;
  mutable std::mutex mutex_;
  std::vector<CameraCoverage> cameras_;
  std::vector<std::vector<int>> pairs_;
  std::string calib_state_ = "idle", calib_error_;
  nlohmann::json calib_report_;
  std::atomic<bool> quit_{false};
  std::thread thread_, calib_thread_;
};

/// The angle between the board's normal and the camera's viewing direction implied by an
/// accepted detection, degrees (0: facing the camera), from the homography of the board plane
/// to the image (the ratio of its Jacobian's singular values at the corners' centroid); -1 when
/// fewer than 4 corners or a degenerate fit.
double BoardTiltDeg(const Board& board, const std::vector<int>& ids,
                    const std::vector<Eigen::Vector2d>& corners_px);

}  // namespace mvcap
