#include "calibration/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <set>
#include <stdexcept>

namespace mvcap {
namespace {

std::set<int> Cells(const BoardDetection& d, int width, int height, int grid) {
  std::set<int> cells;
  for (const Eigen::Vector2d& p : d.corners_px) {
    const int cx = std::clamp(static_cast<int>((p.x() + 0.5) / width * grid), 0, grid - 1);
    const int cy = std::clamp(static_cast<int>((p.y() + 0.5) / height * grid), 0, grid - 1);
    cells.insert(cy * grid + cx);
  }
  return cells;
}

}  // namespace

void IntrinsicsOptions::Check() const {
  if (num_dist != 0 && num_dist != 4 && num_dist != 5 && num_dist != 8)
    throw std::invalid_argument("IntrinsicsOptions: num_dist must be 0, 4, 5 or 8");
  if (max_frames < 0) throw std::invalid_argument("IntrinsicsOptions: max_frames must be >= 0");
  if (min_frames < 1) throw std::invalid_argument("IntrinsicsOptions: min_frames must be >= 1");
  if (max_frames > 0 && max_frames < min_frames)
    throw std::invalid_argument("IntrinsicsOptions: max_frames < min_frames");
}

int IntrinsicsOptions::OpenCvFlags() const {
  int flags = 0;
  if (fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  if (fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (zero_tangential || num_dist == 0) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (num_dist == 8) flags |= cv::CALIB_RATIONAL_MODEL;
  if (num_dist <= 4) flags |= cv::CALIB_FIX_K3;
  if (num_dist == 0) flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2;
  return flags;
}

std::string IntrinsicsSummary::BriefReport() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s: %d of %d views, RMS %.4f px, coverage %.0f%%",
                success ? "ok" : message.c_str(), frames_used, frames_available, rms_px,
                100 * coverage);
  return buf;
}

double ImageCoverage(const std::vector<BoardDetection>& views, int width, int height, int grid) {
  std::set<int> cells;
  for (const BoardDetection& d : views) {
    if (!d.ok()) continue;
    const std::set<int> c = Cells(d, width, height, grid);
    cells.insert(c.begin(), c.end());
  }
  return static_cast<double>(cells.size()) / (grid * grid);
}

namespace {

// Greedy coverage selection of at most `max_frames` of the `usable` views (all of them when
// max_frames is 0 or not fewer): each step takes the view adding the most new cells of a
// 10 x 10 image grid (ties: more corners). Returns view indices in increasing order.
std::vector<int> ChooseCoverageViews(const std::vector<BoardDetection>& views,
                                     const std::vector<int>& usable, int width, int height,
                                     int max_frames) {
  if (max_frames == 0 || static_cast<int>(usable.size()) <= max_frames) return usable;
  std::vector<int> chosen;
  const int grid = 10;
  std::vector<std::set<int>> cells;
  for (int v : usable) cells.push_back(Cells(views[v], width, height, grid));
  std::vector<int> covered_count(grid * grid, 0);
  std::vector<bool> taken(usable.size(), false);
  while (static_cast<int>(chosen.size()) < max_frames) {
    double best_score = -1;
    int best = -1;
    for (size_t k = 0; k < usable.size(); ++k) {
      if (taken[k]) continue;
      double score = 0;
      for (int c : cells[k]) score += 1.0 / (1 + covered_count[c]);
      score += 1e-3 * views[usable[k]].ids.size();
      if (score > best_score) {
        best_score = score;
        best = static_cast<int>(k);
      }
    }
    if (best < 0) break;
    taken[best] = true;
    for (int c : cells[best]) ++covered_count[c];
    chosen.push_back(usable[best]);
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

// The chosen views' corners for calibrateCamera. Each view sees one side: its corners in that
// side's own frame (z = 0, as calibrateCamera's planar initialization wants), beside their
// pixels. Throws std::invalid_argument on a corner id outside the board.
void PlanarCorrespondences(const Board& board, const std::vector<BoardDetection>& views,
                           const std::vector<int>& chosen,
                           std::vector<std::vector<cv::Point3f>>* object_points,
                           std::vector<std::vector<cv::Point2f>>* image_points) {
  const Eigen::MatrixX3d obj = board.CornersInSide();
  const int per_side = board.NumCornersPerSide();
  for (int v : chosen) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> i;
    for (size_t k = 0; k < views[v].ids.size(); ++k) {
      if (views[v].ids[k] < 0 || views[v].ids[k] >= board.NumCorners())
        throw std::invalid_argument("CalibrateIntrinsics: corner id out of range");
      const int id = views[v].ids[k] % per_side;
      o.emplace_back(static_cast<float>(obj(id, 0)), static_cast<float>(obj(id, 1)), 0.f);
      i.emplace_back(static_cast<float>(views[v].corners_px[k].x()),
                     static_cast<float>(views[v].corners_px[k].y()));
    }
    object_points->push_back(std::move(o));
    image_points->push_back(std::move(i));
  }
}

// calibrateCamera on the correspondences into K (3 x 3, starting from the image centre) and
// dist (1 x 5, or 1 x 8 for num_dist 8); returns the RMS in pixels and each view's RMS in
// per_view. OpenCV initializes planar targets itself (initIntrinsicParams2D), then refines
// every parameter at once; with strong distortion and partial views that can end in a wrong
// minimum (measured on the rendered fixture: one camera of eight at 4.4 px RMS, focal length
// off by half, on exact corners). So first a model with k1 only, then the full model from it
// (CALIB_USE_INTRINSIC_GUESS), keeping the better of that and the direct fit. Throws
// cv::Exception when both fail.
double StagedCalibrateCamera(const std::vector<std::vector<cv::Point3f>>& object_points,
                             const std::vector<std::vector<cv::Point2f>>& image_points, int width,
                             int height, const IntrinsicsOptions& options, cv::Mat* K,
                             cv::Mat* dist, cv::Mat* per_view) {
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intr, std_extr;
  const int flags = options.OpenCvFlags();
  const cv::TermCriteria term(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, DBL_EPSILON);
  cv::Mat K1 = K->clone(), dist1 = cv::Mat::zeros(1, 5, CV_64F);
  double staged = std::numeric_limits<double>::infinity();
  try {
    const int simple = flags | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
    cv::calibrateCamera(object_points, image_points, cv::Size(width, height), K1, dist1, rvecs,
                        tvecs, simple & ~cv::CALIB_RATIONAL_MODEL, term);
    if (options.num_dist == 8) {
      cv::Mat d8 = cv::Mat::zeros(1, 8, CV_64F);
      for (int k = 0; k < 5; ++k) d8.at<double>(0, k) = dist1.at<double>(0, k);
      dist1 = d8;
    }
    staged = cv::calibrateCamera(object_points, image_points, cv::Size(width, height), K1, dist1,
                                 rvecs, tvecs, std_intr, std_extr, *per_view,
                                 flags | cv::CALIB_USE_INTRINSIC_GUESS, term);
  } catch (const cv::Exception&) {
    staged = std::numeric_limits<double>::infinity();  // the direct fit decides
  }
  cv::Mat std_intr2, std_extr2, per_view2;
  std::vector<cv::Mat> rvecs2, tvecs2;
  double direct = std::numeric_limits<double>::infinity();
  try {
    direct = cv::calibrateCamera(object_points, image_points, cv::Size(width, height), *K, *dist,
                                 rvecs2, tvecs2, std_intr2, std_extr2, per_view2, flags, term);
  } catch (const cv::Exception&) {
    if (!std::isfinite(staged)) throw;
  }
  if (std::isfinite(staged) && !(direct < staged)) {
    *K = K1;
    *dist = dist1;
    return staged;
  }
  *per_view = per_view2;
  return direct;
}

}  // namespace

bool CalibrateIntrinsics(const Board& board, const std::vector<BoardDetection>& views, int width,
                         int height, const IntrinsicsOptions& options, Camera* camera,
                         IntrinsicsSummary* summary, std::string* error) {
  options.Check();
  board.Check();
  if (width <= 0 || height <= 0) throw std::invalid_argument("CalibrateIntrinsics: bad image size");
  *summary = IntrinsicsSummary();
  const std::string label = "camera " + camera->name;
  std::vector<int> usable;
  for (size_t v = 0; v < views.size(); ++v)
    if (views[v].ok() && views[v].ids.size() >= 6 && CornersSpanPlane(board, views[v]))
      usable.push_back(static_cast<int>(v));
  summary->frames_available = static_cast<int>(usable.size());
  if (static_cast<int>(usable.size()) < options.min_frames) {
    summary->termination = IntrinsicsTermination::kTooFewViews;
    summary->message = "too few views";
    *error = label + ": only " + std::to_string(usable.size()) + " usable board views (need " +
             std::to_string(options.min_frames) + "); show it the board in more frames";
    return false;
  }
  const std::vector<int> chosen =
      ChooseCoverageViews(views, usable, width, height, options.max_frames);
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  PlanarCorrespondences(board, views, chosen, &object_points, &image_points);
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  K.at<double>(0, 2) = (width - 1) / 2.0;
  K.at<double>(1, 2) = (height - 1) / 2.0;
  cv::Mat dist = cv::Mat::zeros(1, options.num_dist == 8 ? 8 : 5, CV_64F);
  cv::Mat per_view;
  double rms = 0;
  try {
    rms = StagedCalibrateCamera(object_points, image_points, width, height, options, &K, &dist,
                                &per_view);
  } catch (const cv::Exception& e) {
    summary->termination = IntrinsicsTermination::kCalibrateCameraFailed;
    summary->message = "calibrateCamera failed";
    *error = label + ": calibrateCamera failed (" + e.msg + ")";
    return false;
  }
  if (!std::isfinite(rms) || K.at<double>(0, 0) <= 0) {
    summary->termination = IntrinsicsTermination::kDiverged;
    summary->message = "calibrateCamera diverged";
    *error = label + ": calibrateCamera diverged; check board.yaml and the views";
    return false;
  }
  Eigen::Matrix3d K_e;
  cv::cv2eigen(K, K_e);
  K_e(0, 1) = 0;
  camera->K = K_e;
  camera->image_width = width;
  camera->image_height = height;
  camera->dist.assign(options.num_dist, 0.0);
  for (int k = 0; k < options.num_dist; ++k) camera->dist[k] = dist.at<double>(0, k);
  summary->success = true;
  summary->termination = IntrinsicsTermination::kCalibrated;
  summary->message = "ok";
  summary->rms_px = rms;
  summary->frames = chosen;
  summary->frames_used = static_cast<int>(chosen.size());
  for (int v = 0; v < per_view.rows; ++v)
    summary->per_frame_rms_px.push_back(per_view.at<double>(v));
  std::vector<BoardDetection> used;
  for (int v : chosen) used.push_back(views[v]);
  summary->coverage = ImageCoverage(used, width, height);
  return true;
}

}  // namespace mvcap
