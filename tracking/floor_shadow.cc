#include "tracking/floor_shadow.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>

#include "core/parallel_for.h"

namespace mvcap {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The floor point (world z = 0) of camera `from`'s pixel, or nothing when the ray does not
// descend to the floor within `max_distance_m`.
std::optional<Eigen::Vector3d> FloorPoint(const Camera& from, const Eigen::Vector2d& px,
                                          double max_distance_m) {
  const Eigen::Vector3d origin = from.CenterInWorld();
  const Eigen::Vector3d ray = from.RayInWorld(px);
  if (!(ray.z() < -1e-9) || !(origin.z() > 0)) return std::nullopt;
  const double t = -origin.z() / ray.z();
  if (t > max_distance_m) return std::nullopt;
  return origin + t * ray;
}

// Grid of camera `to`'s pixels seeing the floor points of camera `from`'s grid nodes.
cv::Mat PairGrid(const Camera& from, const Camera& to, int step, double max_distance_m) {
  const int gw = (from.image_width - 1) / step + 2, gh = (from.image_height - 1) / step + 2;
  cv::Mat grid(gh, gw, CV_32FC2, cv::Scalar(kNaN, kNaN));
  for (int gy = 0; gy < gh; ++gy)
    for (int gx = 0; gx < gw; ++gx) {
      const auto floor_point =
          FloorPoint(from, Eigen::Vector2d(gx * step, gy * step), max_distance_m);
      if (!floor_point) continue;
      const auto px = to.Project(*floor_point);
      if (px) grid.at<cv::Vec2f>(gy, gx) = cv::Vec2f(px->x(), px->y());
    }
  return grid;
}

// Bilinear interpolation of `grid` at image pixel (x, y); false when a node is NaN.
bool Interpolate(const cv::Mat& grid, int step, int x, int y, float* qx, float* qy) {
  const int gx = x / step, gy = y / step;
  const float fx = static_cast<float>(x - gx * step) / step;
  const float fy = static_cast<float>(y - gy * step) / step;
  const cv::Vec2f& a = grid.at<cv::Vec2f>(gy, gx);
  const cv::Vec2f& b = grid.at<cv::Vec2f>(gy, gx + 1);
  const cv::Vec2f& c = grid.at<cv::Vec2f>(gy + 1, gx);
  const cv::Vec2f& d = grid.at<cv::Vec2f>(gy + 1, gx + 1);
  if (std::isnan(a[0]) || std::isnan(b[0]) || std::isnan(c[0]) || std::isnan(d[0])) return false;
  const float wa = (1 - fx) * (1 - fy), wb = fx * (1 - fy), wc = (1 - fx) * fy, wd = fx * fy;
  *qx = wa * a[0] + wb * b[0] + wc * c[0] + wd * d[0];
  *qy = wa * a[1] + wb * b[1] + wc * c[1] + wd * d[1];
  return true;
}

}  // namespace

FloorShadowTest::FloorShadowTest(const std::vector<Camera>& cameras,
                                 const FloorShadowOptions& options, double shadow_min_brightness)
    : cameras_(cameras), options_(options), shadow_min_brightness_(shadow_min_brightness) {
  options_.Check();
  if (cameras_.size() < 2) throw std::invalid_argument("FloorShadowTest: needs two cameras");
  const int n = num_cameras();
  BuildStage();
  grids_.resize(n * n);
  for (int c = 0; c < n; ++c)
    for (int o = 0; o < n; ++o)
      if (o != c)
        grids_[c * n + o] = PairGrid(cameras_[c], cameras_[o], options_.grid_step_px,
                                     options_.max_floor_distance_m);
}

void FloorShadowTest::BuildStage() {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Camera& cam : cameras_) centre += cam.CenterInWorld().head<2>();
  centre /= static_cast<double>(cameras_.size());
  double radius = 0;
  for (const Camera& cam : cameras_)
    radius = std::max(radius, (cam.CenterInWorld().head<2>() - centre).norm());
  const int step = options_.grid_step_px;
  on_stage_.clear();
  for (const Camera& cam : cameras_) {
    const int gw = (cam.image_width - 1) / step + 2, gh = (cam.image_height - 1) / step + 2;
    cv::Mat stage = cv::Mat::zeros(gh, gw, CV_8U);
    for (int gy = 0; gy < gh; ++gy)
      for (int gx = 0; gx < gw; ++gx) {
        const auto p =
            FloorPoint(cam, Eigen::Vector2d(gx * step, gy * step), options_.max_floor_distance_m);
        if (p && (p->head<2>() - centre).norm() <= radius) stage.at<uchar>(gy, gx) = 1;
      }
    on_stage_.push_back(stage);
  }
}

void FloorShadowTest::Apply(std::vector<PixelClasses>* classes,
                            std::vector<FloorShadowStats>* stats) const {
  const int n = num_cameras();
  if (static_cast<int>(classes->size()) != n)
    throw std::invalid_argument("FloorShadowTest::Apply: one PixelClasses per camera needed");
  for (int c = 0; c < n; ++c) {
    const PixelClasses& pc = (*classes)[c];
    if (!pc.labels.empty() &&
        (pc.labels.cols != cameras_[c].image_width || pc.labels.rows != cameras_[c].image_height ||
         pc.ratio.size() != pc.labels.size() || pc.chroma.size() != pc.labels.size() ||
         pc.ratio_noise.size() != pc.labels.size()))
      throw std::invalid_argument("FloorShadowTest::Apply: " + cameras_[c].name +
                                  ": classes differ from the camera's image size");
  }
  std::vector<cv::Mat> labels(n);
  std::vector<FloorShadowStats> local(n);
  ParallelForPooled(n, n, [&](int c) {
    if (!(*classes)[c].labels.empty()) ApplyToCamera(c, *classes, &labels[c], &local[c]);
  });
  for (int c = 0; c < n; ++c)
    if (!labels[c].empty()) (*classes)[c].labels = labels[c];
  if (stats) *stats = std::move(local);
}

void FloorShadowTest::ApplyToCamera(int c, const std::vector<PixelClasses>& in, cv::Mat* labels,
                                    FloorShadowStats* stats) const {
  const int n = num_cameras(), step = options_.grid_step_px;
  const PixelClasses& self = in[c];
  *labels = self.labels.clone();
  const float max_chroma = static_cast<float>(options_.max_relative_chroma);
  const float tolerance = static_cast<float>(options_.ratio_tolerance);
  const float k = static_cast<float>(options_.noise_sigmas);
  const float single_min = static_cast<float>(shadow_min_brightness_);
  const float min_ratio =
      static_cast<float>(std::min(options_.darkest_shadow_ratio, shadow_min_brightness_));
  const float dark_hue = static_cast<float>(options_.max_dark_hue_shift);
  // The background's hue: relative chroma distance at most max_chroma; below the single-camera
  // shadow range, at most max_dark_hue_shift times the ratio (the distance relative to the
  // pixel's own colour: a shadow scales the colour vector, a dark garment turns it).
  const auto keeps_hue = [&](float r, float d) {
    return r >= single_min ? d <= max_chroma : d <= dark_hue * r;
  };
  const cv::Rect region = self.region & cv::Rect(0, 0, self.labels.cols, self.labels.rows);
  for (int y = region.y; y < region.y + region.height; ++y) {
    const uchar* label = self.labels.ptr<uchar>(y);
    const float* ratio = self.ratio.ptr<float>(y);
    const float* chroma = self.chroma.ptr<float>(y);
    const float* noise = self.ratio_noise.ptr<float>(y);
    uchar* out = labels->ptr<uchar>(y);
    for (int x = region.x; x < region.x + region.width; ++x) {
      // Re-decided: darker than the background beyond the noise, with its chroma.
      if (label[x] == 0) continue;
      // A cast shadow lies on the floor: a pixel whose ray meets it nowhere inside the
      // cameras' ring (a wall, the floor beyond a wall) is no shadow.
      if (label[x] == PixelClasses::kShadow && ratio[x] < 1.0f - tolerance - k * noise[x] &&
          !on_stage_[c].at<uchar>((y + step / 2) / step, (x + step / 2) / step)) {
        out[x] = PixelClasses::kForeground;
        ++stats->to_foreground_px;
        continue;
      }
      if (!keeps_hue(ratio[x], chroma[x]) || ratio[x] < min_ratio ||
          ratio[x] >= 1.0f - k * noise[x])
        continue;
      int agree = 0, disagree = 0;
      for (int o = 0; o < n; ++o) {
        if (o == c || in[o].labels.empty()) continue;
        float qx, qy;
        if (!Interpolate(grids_[c * n + o], step, x, y, &qx, &qy)) continue;
        const int u = static_cast<int>(std::lround(qx)), v = static_cast<int>(std::lround(qy));
        if (u < 0 || v < 0 || u >= in[o].labels.cols || v >= in[o].labels.rows) continue;
        // Another colour there: the performer hides that floor point from camera o.
        const float other = in[o].ratio.at<float>(v, u);
        if (!keeps_hue(other, in[o].chroma.at<float>(v, u))) continue;
        const float other_noise = in[o].ratio_noise.at<float>(v, u);
        const float allowed = tolerance + k * std::hypot(noise[x], other_noise);
        // Brighter than the lit floor or darker than any shadow: something (a white or a black
        // shoe) covers that floor point.
        if (other > 1.0f + tolerance + k * other_noise || other < min_ratio) continue;
        // Below one camera's shadow range a pixel that does not match is more likely a dark
        // shoe or garment hiding the floor point than the floor: it confirms, never contradicts.
        if (std::abs(other - ratio[x]) <= allowed)
          ++agree;
        else if (other >= single_min)
          ++disagree;
      }
      if (label[x] == PixelClasses::kShadow && disagree >= options_.min_votes && disagree > agree) {
        out[x] = PixelClasses::kForeground;
        ++stats->to_foreground_px;
      } else if (label[x] == PixelClasses::kForeground && agree >= options_.min_votes &&
                 disagree == 0) {
        out[x] = PixelClasses::kShadow;
        ++stats->to_shadow_px;
      }
    }
  }
}

}  // namespace mvcap
