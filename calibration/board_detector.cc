#include "calibration/board_detector.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <thread>

#include "capture/take_reader.h"
#include "core/atomic_file.h"

namespace mvcap {
namespace {

cv::Mat ToGrey(const cv::Mat& image) {
  cv::Mat grey;
  if (image.channels() == 1) {
    grey = image;
  } else if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    throw std::invalid_argument("DetectBoard: image must have 1, 3 or 4 channels");
  }
  if (grey.depth() != CV_8U) {
    cv::Mat g8;
    grey.convertTo(g8, CV_8U);
    grey = g8;
  }
  return grey;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// 1 / edge width near a corner: 2 * max central-difference gradient / local contrast.
double CornerSharpness(const cv::Mat& grey, const cv::Point2f& p, int radius) {
  const int x0 = std::max(1, static_cast<int>(std::lround(p.x)) - radius);
  const int y0 = std::max(1, static_cast<int>(std::lround(p.y)) - radius);
  const int x1 = std::min(grey.cols - 2, static_cast<int>(std::lround(p.x)) + radius);
  const int y1 = std::min(grey.rows - 2, static_cast<int>(std::lround(p.y)) + radius);
  if (x1 <= x0 || y1 <= y0) return 0;
  double gmax = 0;
  int lo = 255, hi = 0;
  for (int y = y0; y <= y1; ++y) {
    const uint8_t* row = grey.ptr<uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      lo = std::min<int>(lo, row[x]);
      hi = std::max<int>(hi, row[x]);
      const double gx = 0.5 * (row[x + 1] - row[x - 1]);
      const double gy = 0.5 * (grey.ptr<uint8_t>(y + 1)[x] - grey.ptr<uint8_t>(y - 1)[x]);
      gmax = std::max(gmax, std::hypot(gx, gy));
    }
  }
  if (hi - lo < 10) return 0;
  return std::min(1.0, 2.0 * gmax / (hi - lo));
}

// Drops homography outliers; returns the outlier fraction (0 when too few points to judge).
double HomographyOutlierFraction(const Board& board, BoardDetection* det, double square_px,
                                 const BoardDetectorOptions& options) {
  const size_t n = det->ids.size();
  if (n < 8) return 0;
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  std::vector<cv::Point2f> src, dst;
  for (size_t k = 0; k < n; ++k) {
    src.emplace_back(static_cast<float>(corners(det->ids[k], 0)),
                     static_cast<float>(corners(det->ids[k], 1)));
    dst.emplace_back(static_cast<float>(det->corners_px[k].x()),
                     static_cast<float>(det->corners_px[k].y()));
  }
  const double thr = std::max(options.max_homography_error_px, 0.15 * square_px);
  cv::Mat mask;
  const cv::Mat H = cv::findHomography(src, dst, cv::RANSAC, thr, mask, 2000, 0.999);
  if (H.empty()) return 1.0;
  BoardDetection kept = *det;
  kept.ids.clear();
  kept.corners_px.clear();
  for (size_t k = 0; k < n; ++k) {
    if (mask.at<uint8_t>(static_cast<int>(k))) {
      kept.ids.push_back(det->ids[k]);
      kept.corners_px.push_back(det->corners_px[k]);
    }
  }
  const double outliers = 1.0 - static_cast<double>(kept.ids.size()) / n;
  if (outliers <= 0.2) *det = kept;
  return outliers;
}

void DetectCharuco(const Board& board, const cv::Mat& grey_in, const BoardDetectorOptions& options,
                   BoardDetection* det, std::vector<double>* square_px_out) {
  cv::Mat grey = board.inverted ? cv::Mat(255 - grey_in) : grey_in;
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(Board::DictionaryId(board.dictionary));
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  std::vector<std::vector<cv::Point2f>> mcorners, rejected;
  std::vector<int> mids;
  cv::aruco::detectMarkers(grey, dict, mcorners, mids, params, rejected);

  const Eigen::MatrixX3d marker_obj = board.MarkerCornersInBoard();
  const int num_markers = static_cast<int>(marker_obj.rows() / 4);
  // Square (i, j) -> marker id, and detected marker id -> image corners.
  std::vector<int> square_marker(board.squares_x * board.squares_y, -1);
  int next = 0;
  for (int j = 0; j < board.squares_y; ++j)
    for (int i = 0; i < board.squares_x; ++i)
      if (board.SquareHasMarker(i, j)) square_marker[j * board.squares_x + i] = next++;
  // Markers of each side by the side's own marker index; a camera sees one side, so the side
  // with more markers is kept (a double-sided board's ids tell which one it is).
  std::map<int, std::vector<cv::Point2f>> found;
  int side = 0;
  for (int s = 0; s < board.NumSides(); ++s) {
    const int first = board.FirstMarkerId(s);
    std::map<int, std::vector<cv::Point2f>> side_found;
    for (size_t m = 0; m < mids.size(); ++m) {
      const int local = mids[m] - first;
      if (local < 0 || local >= num_markers) continue;
      if (side_found.count(local)) {  // the same id twice: neither can be trusted
        side_found[local].clear();
      } else {
        side_found[local] = mcorners[m];
      }
    }
    for (auto it = side_found.begin(); it != side_found.end();)
      it = it->second.empty() ? side_found.erase(it) : ++it;
    if (side_found.size() > found.size()) {
      found = std::move(side_found);
      side = s;
    }
  }
  const int id_offset = side * board.NumCornersPerSide();
  det->num_markers = static_cast<int>(found.size());
  if (found.empty()) {
    det->rejected = "board not found";
    return;
  }

  const int nx = board.squares_x - 1, ny = board.squares_y - 1;
  const double s = board.square_size;
  std::vector<cv::Point2f> predicted;
  std::vector<int> ids;
  std::vector<double> square_px, gaps_px;
  for (int cj = 0; cj < ny; ++cj) {
    for (int ci = 0; ci < nx; ++ci) {
      std::vector<cv::Point2f> src, dst;
      for (int dj = 0; dj <= 1; ++dj)
        for (int di = 0; di <= 1; ++di) {
          const int m = square_marker[(cj + dj) * board.squares_x + (ci + di)];
          if (m < 0) continue;
          const auto f = found.find(m);
          if (f == found.end()) continue;
          for (int k = 0; k < 4; ++k) {
            src.emplace_back(static_cast<float>(marker_obj(4 * m + k, 0)),
                             static_cast<float>(marker_obj(4 * m + k, 1)));
            dst.push_back(f->second[k]);
          }
        }
      if (src.size() < 4) continue;
      const cv::Mat H = cv::findHomography(src, dst, 0);
      if (H.empty()) continue;
      std::vector<cv::Point2f> in = {cv::Point2f(static_cast<float>((ci + 1) * s),
                                                 static_cast<float>((cj + 1) * s)),
                                     cv::Point2f(static_cast<float>((ci + 2) * s),
                                                 static_cast<float>((cj + 1) * s)),
                                     cv::Point2f(static_cast<float>((ci + 1) * s),
                                                 static_cast<float>((cj + 2) * s))},
                               out;
      cv::perspectiveTransform(in, out, H);
      const double sq = 0.5 * (cv::norm(out[1] - out[0]) + cv::norm(out[2] - out[0]));
      const double gap_px = 0.5 * (1.0 - board.marker_size / board.square_size) *
                            std::min(cv::norm(out[1] - out[0]), cv::norm(out[2] - out[0]));
      if (gap_px < options.min_marker_gap_px) continue;
      if (out[0].x < 0 || out[0].y < 0 || out[0].x > grey.cols - 1 || out[0].y > grey.rows - 1)
        continue;
      predicted.push_back(out[0]);
      ids.push_back(cj * nx + ci);
      square_px.push_back(sq);
      gaps_px.push_back(gap_px);
    }
  }
  // cornerSubPix, one call per corner since the window follows the local square size.
  for (size_t k = 0; k < predicted.size(); ++k) {
    int hw = options.subpix_half_window_px;
    // As large as the board allows: half a pixel inside the marker gap (see the option).
    if (hw <= 0) hw = std::clamp(static_cast<int>(gaps_px[k] - 0.5), 2, 8);
    const cv::Point2f p = predicted[k];
    if (p.x < hw + 1 || p.y < hw + 1 || p.x > grey.cols - hw - 2 || p.y > grey.rows - hw - 2)
      continue;
    std::vector<cv::Point2f> one = {p};
    cv::cornerSubPix(grey, one, cv::Size(hw, hw), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    if (cv::norm(one[0] - p) > options.max_subpix_shift_squares * square_px[k]) continue;
    det->ids.push_back(ids[k] + id_offset);
    det->corners_px.emplace_back(one[0].x, one[0].y);
    square_px_out->push_back(square_px[k]);
  }
}

void DetectChessboard(const Board& board, const cv::Mat& grey, const BoardDetectorOptions& options,
                      BoardDetection* det, std::vector<double>* square_px) {
  const cv::Size size(board.inner_corners_x, board.inner_corners_y);
  std::vector<cv::Point2f> corners;
  bool found;
  if (options.chessboard_method == "classic") {
    found = cv::findChessboardCorners(
        grey, size, corners,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (found)
      cv::cornerSubPix(
          grey, corners, cv::Size(11, 11), cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.0001));
  } else {
    found = cv::findChessboardCornersSB(grey, size, corners,
                                        cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  }
  if (!found || corners.size() != static_cast<size_t>(size.area())) {
    det->rejected = "board not found";
    return;
  }
  for (int k = 0; k < size.area(); ++k) {
    det->ids.push_back(k);
    det->corners_px.emplace_back(corners[k].x, corners[k].y);
    const int i = k % size.width, j = k / size.width;
    const int k2 = i + 1 < size.width ? k + 1 : k - 1;
    const int k3 = j + 1 < size.height ? k + size.width : k - size.width;
    square_px->push_back(0.5 *
                         (cv::norm(corners[k2] - corners[k]) + cv::norm(corners[k3] - corners[k])));
  }
}

}  // namespace

bool CornersSpanPlane(const Board& board, const BoardDetection& det) {
  if (det.ids.size() < 4) return false;
  const Eigen::MatrixX3d corners = board.CornersInBoard();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int id : det.ids) mean += corners.row(id).head<2>().transpose();
  mean /= det.ids.size();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int id : det.ids) {
    const Eigen::Vector2d d = corners.row(id).head<2>().transpose() - mean;
    cov += d * d.transpose();
  }
  cov /= det.ids.size();
  const double min_eig =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(cov).eigenvalues().minCoeff();
  // Two full rows of corners one square apart have a variance of (square / 2)^2 across them.
  return min_eig > std::pow(0.2 * board.square_size, 2);
}

void BoardDetectorOptions::Check() const {
  if (min_corners < 4)
    throw std::invalid_argument("BoardDetectorOptions: min_corners must be >= 4");
  if (min_sharpness < 0 || min_sharpness > 1)
    throw std::invalid_argument("BoardDetectorOptions: min_sharpness must be in [0, 1]");
  if (subpix_half_window_px < 0)
    throw std::invalid_argument("BoardDetectorOptions: subpix_half_window_px must be >= 0");
  if (min_marker_gap_px < 0)
    throw std::invalid_argument("BoardDetectorOptions: min_marker_gap_px must be >= 0");
  if (!(max_subpix_shift_squares > 0) || !(max_homography_error_px > 0))
    throw std::invalid_argument("BoardDetectorOptions: thresholds must be positive");
  if (chessboard_method != "sb" && chessboard_method != "classic")
    throw std::invalid_argument(
        "BoardDetectorOptions: chessboard_method must be 'sb' or 'classic'");
}

BoardDetection DetectBoard(const Board& board, const cv::Mat& image,
                           const BoardDetectorOptions& options) {
  options.Check();
  board.Check();
  if (image.empty()) throw std::invalid_argument("DetectBoard: empty image");
  const cv::Mat grey = ToGrey(image);
  BoardDetection det;
  std::vector<double> square_px;
  if (board.IsCharuco()) {
    DetectCharuco(board, grey, options, &det, &square_px);
  } else {
    DetectChessboard(board, grey, options, &det, &square_px);
  }
  if (!det.rejected.empty()) return det;
  const double median_square_px = Median(square_px);
  std::vector<double> sharp;
  for (size_t k = 0; k < det.corners_px.size(); ++k) {
    const int r = std::clamp(static_cast<int>(0.2 * square_px[k]), 3, 10);
    sharp.push_back(CornerSharpness(grey,
                                    cv::Point2f(static_cast<float>(det.corners_px[k].x()),
                                                static_cast<float>(det.corners_px[k].y())),
                                    r));
  }
  det.sharpness = Median(sharp);
  const double outliers = HomographyOutlierFraction(board, &det, median_square_px, options);
  if (outliers > 0.2) {
    det.rejected = "inconsistent geometry (" + std::to_string(static_cast<int>(100 * outliers)) +
                   "% of the corners off the board plane; does board.yaml match the board?)";
    return det;
  }
  if (static_cast<int>(det.ids.size()) < options.min_corners) {
    det.rejected = "too few corners (" + std::to_string(det.ids.size()) + " < " +
                   std::to_string(options.min_corners) + ")";
    return det;
  }
  if (!CornersSpanPlane(board, det)) {
    det.rejected = "too few corners (all on one line of the board)";
    return det;
  }
  if (options.min_sharpness > 0 && det.sharpness < options.min_sharpness) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "blurred (edge sharpness %.3f < %.3f)", det.sharpness,
                  options.min_sharpness);
    det.rejected = buf;
    return det;
  }
  return det;
}

int TakeDetections::NumAccepted(int camera) const {
  int n = 0;
  for (const BoardDetection& d : per_camera.at(camera)) n += d.ok();
  return n;
}

void TakeDetectionOptions::Check() const {
  detector.Check();
  if (frame_step < 1) throw std::invalid_argument("TakeDetectionOptions: frame_step must be >= 1");
  if (num_threads < 1)
    throw std::invalid_argument("TakeDetectionOptions: num_threads must be >= 1");
}

bool DetectBoardInTake(const Take& take, const Board& board, const TakeDetectionOptions& options,
                       TakeDetections* detections, std::string* error) {
  options.Check();
  board.Check();
  std::unique_ptr<TakeReader> reader = TakeReader::Open(take, error);
  if (!reader) return false;
  const int nc = static_cast<int>(take.cameras.size());
  TakeDetections out;
  out.num_frames = take.frame_count;
  for (const TakeCamera& cam : take.cameras) {
    out.camera_names.push_back(cam.name);
    out.image_widths.push_back(cam.width);
    out.image_heights.push_back(cam.height);
    BoardDetection skipped;
    skipped.rejected = "not processed";
    out.per_camera.emplace_back(static_cast<size_t>(take.frame_count), skipped);
  }
  out.timestamps_ns = TakeTimestampsNs(take);
  std::vector<cv::Mat> images;
  for (int64_t f = 0; f < take.frame_count; ++f) {
    std::string read_error;
    if (!reader->Read(&images, &read_error)) {
      *error = read_error.empty()
                   ? take.dir + ": take ended at frame " + std::to_string(f) +
                         " before its frame_count " + std::to_string(take.frame_count)
                   : read_error;
      return false;
    }
    if (f % options.frame_step != 0) continue;
    for (int c = 0; c < nc; ++c) {
      if (images[c].cols != take.cameras[c].width || images[c].rows != take.cameras[c].height) {
        *error = "camera " + take.cameras[c].name + ", frame " + std::to_string(f) + ": image is " +
                 std::to_string(images[c].cols) + "x" + std::to_string(images[c].rows) +
                 " but take.json says " + std::to_string(take.cameras[c].width) + "x" +
                 std::to_string(take.cameras[c].height);
        return false;
      }
    }
    const int threads = std::min(options.num_threads, nc);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        for (int c = t; c < nc; c += threads)
          out.per_camera[c][f] = DetectBoard(board, images[c], options.detector);
      });
    for (std::thread& th : pool) th.join();
  }
  *detections = std::move(out);
  return true;
}

namespace {

nlohmann::json BoardJson(const Board& b) {
  nlohmann::json j = {{"type", b.type}, {"square_size", b.square_size}};
  if (b.IsCharuco()) {
    j["squares_x"] = b.squares_x;
    j["squares_y"] = b.squares_y;
    j["marker_size"] = b.marker_size;
    j["dictionary"] = b.dictionary;
    j["legacy_pattern"] = b.legacy_pattern ? 1 : 0;
    j["inverted"] = b.inverted ? 1 : 0;
    if (b.IsDoubleSided()) {
      j["back_first_marker_id"] = b.back_first_marker_id;
      j["thickness"] = b.thickness;
    }
  } else {
    j["inner_corners_x"] = b.inner_corners_x;
    j["inner_corners_y"] = b.inner_corners_y;
  }
  return j;
}

}  // namespace

std::vector<std::vector<int64_t>> TakeTimestampsNs(const Take& take) {
  std::vector<std::vector<int64_t>> out;
  for (const TakeCamera& cam : take.cameras)
    out.emplace_back(
        cam.timestamps_ns.begin(),
        cam.timestamps_ns.begin() + std::min<int64_t>(take.frame_count, cam.timestamps_ns.size()));
  return out;
}

bool WriteDetections(const std::string& path, const Board& board, const TakeDetections& d,
                     std::string* error) {
  nlohmann::json j;
  j["format"] = "mvcap-detections";
  j["version"] = 1;
  j["board"] = BoardJson(board);
  j["num_frames"] = d.num_frames;
  j["cameras"] = nlohmann::json::array();
  for (size_t c = 0; c < d.camera_names.size(); ++c) {
    nlohmann::json cam = {
        {"name", d.camera_names[c]}, {"width", d.image_widths[c]}, {"height", d.image_heights[c]}};
    nlohmann::json frames = nlohmann::json::array();
    for (const BoardDetection& det : d.per_camera[c]) {
      nlohmann::json corners = nlohmann::json::array();
      for (const Eigen::Vector2d& p : det.corners_px) corners.push_back({p.x(), p.y()});
      frames.push_back({{"ids", det.ids},
                        {"corners_px", corners},
                        {"rejected", det.rejected},
                        {"num_markers", det.num_markers},
                        {"sharpness", det.sharpness}});
    }
    cam["frames"] = frames;
    if (c < d.timestamps_ns.size()) cam["timestamps_ns"] = d.timestamps_ns[c];
    j["cameras"].push_back(cam);
  }
  return WriteFileAtomic(path, j.dump(), error);
}

// Most frames a detections cache may list (as a take.json's limit).
constexpr int64_t kMaxCachedFrames = 100000000;

bool ReadDetections(const std::string& path, const Board& board, TakeDetections* d,
                    std::string* error) {
  std::ifstream is(path);
  if (!is) {
    *error = path + ": cannot open detections cache";
    return false;
  }
  try {
    const nlohmann::json j = nlohmann::json::parse(is);
    if (j.at("format") != "mvcap-detections") {
      *error = path + ": not an mvcap detections file";
      return false;
    }
    if (j.at("board") != BoardJson(board)) {
      *error = path + ": detections were made with another board";
      return false;
    }
    TakeDetections out;
    out.num_frames = j.at("num_frames").get<int64_t>();
    if (out.num_frames < 0 || out.num_frames > kMaxCachedFrames) {
      *error = path + ": num_frames " + std::to_string(out.num_frames) + " is not in 0.." +
               std::to_string(kMaxCachedFrames);
      return false;
    }
    const int num_corners = board.NumCorners();
    for (const auto& cam : j.at("cameras")) {
      out.camera_names.push_back(cam.at("name").get<std::string>());
      const int64_t width = cam.at("width").get<int64_t>(),
                    height = cam.at("height").get<int64_t>();
      if (width <= 0 || height <= 0 || width > 65536 || height > 65536) {
        *error = path + ": camera " + out.camera_names.back() + ": image size " +
                 std::to_string(width) + "x" + std::to_string(height) + " is not in 1..65536";
        return false;
      }
      out.image_widths.push_back(static_cast<int>(width));
      out.image_heights.push_back(static_cast<int>(height));
      std::vector<BoardDetection> frames;
      for (const auto& f : cam.at("frames")) {
        BoardDetection det;
        det.ids = f.at("ids").get<std::vector<int>>();
        for (const auto& p : f.at("corners_px"))
          det.corners_px.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
        det.rejected = f.at("rejected").get<std::string>();
        det.num_markers = f.at("num_markers").get<int>();
        det.sharpness = f.at("sharpness").get<double>();
        if (det.ids.size() != det.corners_px.size()) {
          *error =
              path + ": camera " + out.camera_names.back() + ": ids and corners differ in size";
          return false;
        }
        for (size_t k = 0; k < det.ids.size(); ++k)
          if (det.ids[k] < 0 || det.ids[k] >= num_corners || !det.corners_px[k].allFinite()) {
            *error = path + ": camera " + out.camera_names.back() + ": frame " +
                     std::to_string(frames.size()) + ": corner " + std::to_string(det.ids[k]) +
                     (det.corners_px[k].allFinite() ? " is not a corner of the board (0.." +
                                                          std::to_string(num_corners - 1) + ")"
                                                    : " is not a finite position");
            return false;
          }
        frames.push_back(std::move(det));
      }
      if (static_cast<int64_t>(frames.size()) != out.num_frames) {
        *error = path + ": camera " + out.camera_names.back() + ": wrong number of frames";
        return false;
      }
      out.per_camera.push_back(std::move(frames));
      // Written since time-offset estimation; older caches have none.
      out.timestamps_ns.push_back(cam.contains("timestamps_ns")
                                      ? cam.at("timestamps_ns").get<std::vector<int64_t>>()
                                      : std::vector<int64_t>());
      if (!out.timestamps_ns.back().empty() &&
          static_cast<int64_t>(out.timestamps_ns.back().size()) != out.num_frames) {
        *error = path + ": camera " + out.camera_names.back() + ": wrong number of timestamps";
        return false;
      }
    }
    *d = std::move(out);
  } catch (const nlohmann::json::exception& e) {
    *error = path + ": malformed detections cache (" + e.what() + ")";
    return false;
  }
  return true;
}

}  // namespace mvcap
