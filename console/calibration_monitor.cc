#include "console/calibration_monitor.h"

#include <spdlog/spdlog.h>

#include <Eigen/SVD>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "calibration/board_detector.h"

namespace mvcap {
namespace fs = std::filesystem;

void CalibrationMonitorOptions::Check() const {
  if (grid_cols < 1 || grid_rows < 1)
    throw std::invalid_argument("CalibrationMonitorOptions: empty grid");
  if (cycle_ms < 1) throw std::invalid_argument("CalibrationMonitorOptions: cycle_ms < 1");
  if (frameset_tolerance < 0)
    throw std::invalid_argument("CalibrationMonitorOptions: frameset_tolerance < 0");
}

double BoardTiltDeg(const Board& board, const std::vector<int>& ids,
                    const std::vector<Eigen::Vector2d>& corners_px) {
  if (ids.size() < 4 || ids.size() != corners_px.size()) return -1;
  const Eigen::MatrixX3d in_board = board.CornersInBoard();
  std::vector<cv::Point2d> src, dst;
  cv::Point2d centre(0, 0);
  for (size_t i = 0; i < ids.size(); ++i) {
    src.emplace_back(in_board(ids[i], 0), in_board(ids[i], 1));
    dst.emplace_back(corners_px[i].x(), corners_px[i].y());
    centre += src.back() / static_cast<double>(ids.size());
  }
  const cv::Mat H = cv::findHomography(src, dst, 0);
  if (H.empty()) return -1;
  // d(u, v)/d(x, y) of the homography at the centroid.
  const double x = centre.x, y = centre.y;
  const double w = H.at<double>(2, 0) * x + H.at<double>(2, 1) * y + H.at<double>(2, 2);
  const double u = (H.at<double>(0, 0) * x + H.at<double>(0, 1) * y + H.at<double>(0, 2)) / w;
  const double v = (H.at<double>(1, 0) * x + H.at<double>(1, 1) * y + H.at<double>(1, 2)) / w;
  Eigen::Matrix2d J;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c)
      J(r, c) = (H.at<double>(r, c) - (r == 0 ? u : v) * H.at<double>(2, c)) / w;
  const Eigen::Vector2d s = Eigen::JacobiSVD<Eigen::Matrix2d>(J).singularValues();
  if (!(s(0) > 0)) return -1;
  return std::acos(std::clamp(s(1) / s(0), 0.0, 1.0)) * 180.0 / M_PI;
}

CalibrationMonitor::CalibrationMonitor(LiveSession* live, const Board& board,
                                       const std::string& board_path, const std::string& take_dir,
                                       const std::string& out_dir, StageRunner run_stage,
                                       const CalibrationMonitorOptions& options)
    : live_(live),
      board_(board),
      board_path_(board_path),
      take_dir_(take_dir),
      out_dir_(out_dir),
      run_stage_(std::move(run_stage)),
      options_(options) {
  options_.Check();
  const int n = live_->num_cameras();
  cameras_.resize(n);
  for (CameraCoverage& c : cameras_) {
    c.cells.assign(options_.grid_cols * options_.grid_rows, 0);
    c.tilt_deg.assign(c.cells.size(), -1);
  }
  pairs_.assign(n, std::vector<int>(n, 0));
  thread_ = std::thread([this] { Loop(); });
}

CalibrationMonitor::~CalibrationMonitor() {
  quit_ = true;
  if (thread_.joinable()) thread_.join();
  if (calib_thread_.joinable()) calib_thread_.join();
}

void CalibrationMonitor::Loop() {
  while (!quit_) {
    const auto start = std::chrono::steady_clock::now();
    DetectRound();
    std::this_thread::sleep_until(start + std::chrono::milliseconds(options_.cycle_ms));
  }
}

void CalibrationMonitor::DetectRound() {
  const int n = live_->num_cameras();
  std::vector<int64_t> accepted_id(n, -1);
  for (int c = 0; c < n && !quit_; ++c) {
    const Frame frame = live_->Latest(c);
    if (frame.image.empty()) continue;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (frame.frame_id == cameras_[c].last_id) continue;
      cameras_[c].last_id = frame.frame_id;
    }
    const BoardDetection det = DetectBoard(board_, DisplayImage(frame, 0));
    const double tilt = det.ok() ? BoardTiltDeg(board_, det.ids, det.corners_px) : -1;
    std::lock_guard<std::mutex> lock(mutex_);
    CameraCoverage& cov = cameras_[c];
    cov.processed += 1;
    if (!det.ok()) continue;
    cov.accepted += 1;
    accepted_id[c] = frame.frame_id;
    for (const Eigen::Vector2d& p : det.corners_px) {
      const int col = std::clamp(static_cast<int>(p.x() / frame.image.cols * options_.grid_cols), 0,
                                 options_.grid_cols - 1);
      const int row = std::clamp(static_cast<int>(p.y() / frame.image.rows * options_.grid_rows), 0,
                                 options_.grid_rows - 1);
      cov.cells[row * options_.grid_cols + col] += 1;
      double& t = cov.tilt_deg[row * options_.grid_cols + col];
      t = std::max(t, tilt);
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      if (accepted_id[a] >= 0 && accepted_id[b] >= 0 &&
          std::abs(accepted_id[a] - accepted_id[b]) <= options_.frameset_tolerance)
        pairs_[a][b] += 1;
}

nlohmann::json CalibrationMonitor::Status() const {
  const nlohmann::json live = live_->Status();
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json cams = nlohmann::json::array();
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const CameraCoverage& cov = cameras_[c];
    nlohmann::json cells = nlohmann::json::array(), tilt = nlohmann::json::array();
    int covered = 0;
    for (int r = 0; r < options_.grid_rows; ++r) {
      std::vector<int> row(cov.cells.begin() + r * options_.grid_cols,
                           cov.cells.begin() + (r + 1) * options_.grid_cols);
      std::vector<double> trow(cov.tilt_deg.begin() + r * options_.grid_cols,
                               cov.tilt_deg.begin() + (r + 1) * options_.grid_cols);
      for (int v : row) covered += v > 0;
      cells.push_back(row);
      tilt.push_back(trow);
    }
    cams.push_back({{"name", live["cameras"][c]["name"]},
                    {"processed", cov.processed},
                    {"accepted", cov.accepted},
                    {"cells", cells},
                    {"tilt_deg", tilt},
                    {"covered", static_cast<double>(covered) / cov.cells.size()}});
  }
  nlohmann::json pairs = nlohmann::json::array();
  for (size_t a = 0; a < pairs_.size(); ++a)
    for (size_t b = a + 1; b < pairs_.size(); ++b)
      pairs.push_back({{"a", live["cameras"][a]["name"]},
                       {"b", live["cameras"][b]["name"]},
                       {"co_observations", pairs_[a][b]}});
  return {{"cameras", cams},
          {"pairs", pairs},
          {"grid", {{"cols", options_.grid_cols}, {"rows", options_.grid_rows}}},
          {"calibration",
           {{"state", calib_state_},
            {"error", calib_error_},
            {"report", calib_report_},
            {"take", take_dir_},
            {"out", out_dir_}}}};
}

bool CalibrationMonitor::RunCalibration(std::string* error) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (calib_state_ == "running" || take_dir_.empty() || !run_stage_) {
    if (error)
      *error = calib_state_ == "running" ? "calibration already running"
                                         : "no calibration take to run on";
    return false;
  }
  if (calib_thread_.joinable()) calib_thread_.join();
  calib_state_ = "running";
  calib_error_.clear();
  calib_thread_ = std::thread([this] {
    std::error_code ec;
    fs::create_directories(out_dir_, ec);
    const fs::path out(out_dir_);
    const std::string report = (out / "report.json").string();
    const std::string line = "calibrate --take \"" + take_dir_ + "\" --board \"" + board_path_ +
                             "\" --out \"" + (out / "rig.yaml").string() + "\" --report \"" +
                             report + "\"";
    const std::string failure = run_stage_(line);
    nlohmann::json parsed;
    if (failure.empty()) {
      std::ifstream in(report);
      try {
        parsed = nlohmann::json::parse(in);
      } catch (const nlohmann::json::exception& e) {
        parsed = nullptr;
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    calib_state_ = failure.empty() ? "done" : "failed";
    calib_error_ = failure;
    calib_report_ = parsed;
  });
  return true;
}

}  // namespace mvcap
