#include "tracking/hull_consistency.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mvcap {

void HullConsistencyOptions::Check() const {
  if (!(voxel_m > 0)) throw std::invalid_argument("HullConsistencyOptions: voxel_m must be > 0");
  if (mask_scale < 1)
    throw std::invalid_argument("HullConsistencyOptions: mask_scale must be >= 1");
  if (min_views < 0) throw std::invalid_argument("HullConsistencyOptions: min_views must be >= 0");
  if (close_px < 0) throw std::invalid_argument("HullConsistencyOptions: close_px must be >= 0");
  if (!(hole_fraction >= 0 && hole_fraction <= 1))
    throw std::invalid_argument("HullConsistencyOptions: hole_fraction must be in [0, 1]");
  keep.Check();
}

void HullBoxOptions::Check() const {
  if (!(coarse_voxel_m > 0))
    throw std::invalid_argument("HullBoxOptions: coarse_voxel_m must be > 0");
  if (mask_scale < 1) throw std::invalid_argument("HullBoxOptions: mask_scale must be >= 1");
  if (!(search_max_m.array() > search_min_m.array()).all())
    throw std::invalid_argument("HullBoxOptions: the search box is empty");
  if (!(half_width_m > 0) || !(height_m > 0))
    throw std::invalid_argument("HullBoxOptions: half_width_m and height_m must be > 0");
}

HullConsistency::HullConsistency(const std::vector<Camera>& cameras, const Eigen::AlignedBox3d& box,
                                 const HullConsistencyOptions& options)
    : cameras_(cameras), options_(options) {
  options.Check();
  if (cameras.empty()) throw std::invalid_argument("HullConsistency: no cameras");
  if (box.isEmpty() || !((box.max() - box.min()).array() > 0).all())
    throw std::invalid_argument("HullConsistency: empty box");
  const int nc = static_cast<int>(cameras.size());
  min_views_ = options.min_views > 0 ? options.min_views : std::max(2, nc - 1);
  const double voxel = options.voxel_m;
  const Eigen::Vector3d n = ((box.max() - box.min()) / voxel).array().ceil();
  for (int i = 0; i < n.x(); ++i)
    for (int j = 0; j < n.y(); ++j)
      for (int k = 0; k < n.z(); ++k)
        centres_.push_back(box.min() + voxel * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
  const int scale = options.mask_scale;
  pixels_.resize(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    const int w = cameras[c].image_width / scale, h = cameras[c].image_height / scale;
    pixels_[c].assign(centres_.size(), -1);
    for (size_t v = 0; v < centres_.size(); ++v) {
      const auto px = cameras[c].Project(centres_[v]);
      if (!px) continue;
      // Pixel centres kept: full-resolution x maps to (x + 0.5) / scale - 0.5.
      const int u = static_cast<int>(std::lround((px->x() + 0.5) / scale - 0.5));
      const int r = static_cast<int>(std::lround((px->y() + 0.5) / scale - 0.5));
      if (u >= 0 && r >= 0 && u < w && r < h) pixels_[c][v] = r * w + u;
    }
  }
}

Eigen::Vector3d HullConsistency::VoxelCentre(int v) const {
  if (v < 0 || v >= num_voxels())
    throw std::invalid_argument("HullConsistency::VoxelCentre: index out of range");
  return centres_[static_cast<size_t>(v)];
}

void HullConsistency::CheckMasks(const std::vector<cv::Mat>& masks) const {
  if (masks.size() != cameras_.size())
    throw std::invalid_argument("HullConsistency: " + std::to_string(masks.size()) + " masks for " +
                                std::to_string(cameras_.size()) + " cameras");
  for (size_t c = 0; c < masks.size(); ++c)
    if (!masks[c].empty() &&
        (masks[c].type() != CV_8U || masks[c].cols != cameras_[c].image_width ||
         masks[c].rows != cameras_[c].image_height))
      throw std::invalid_argument("HullConsistency: the mask of camera " + cameras_[c].name +
                                  " is not CV_8U of the camera's size");
}

std::vector<int> HullConsistency::Occupied(const std::vector<cv::Mat>& masks, int min_views) const {
  CheckMasks(masks);
  const int scale = options_.mask_scale;
  std::vector<cv::Mat> small(masks.size());
  for (size_t c = 0; c < masks.size(); ++c)
    if (!masks[c].empty())
      cv::resize(masks[c], small[c],
                 cv::Size(cameras_[c].image_width / scale, cameras_[c].image_height / scale), 0, 0,
                 cv::INTER_AREA);
  std::vector<int> occ;
  for (size_t v = 0; v < centres_.size(); ++v) {
    int votes = 0;
    for (size_t c = 0; c < masks.size(); ++c) {
      const int p = pixels_[c][v];
      if (p >= 0 && !small[c].empty() && small[c].data[p] > 64) ++votes;
    }
    if (votes >= min_views) occ.push_back(static_cast<int>(v));
  }
  return occ;
}

std::vector<double> HullConsistency::Apply(std::vector<cv::Mat>* masks) const {
  if (masks == nullptr) throw std::invalid_argument("HullConsistency::Apply: null masks");
  const std::vector<int> occ = Occupied(*masks, min_views_);
  const int scale = options_.mask_scale;
  std::vector<double> removed(masks->size(), 0.0);
  for (size_t c = 0; c < masks->size(); ++c) {
    cv::Mat& mask = (*masks)[c];
    if (mask.empty()) continue;  // no frame from this camera: nothing to cut
    const int w = cameras_[c].image_width / scale, h = cameras_[c].image_height / scale;
    cv::Mat proj = cv::Mat::zeros(h, w, CV_8U);
    for (int v : occ) {
      const int p = pixels_[c][static_cast<size_t>(v)];
      if (p >= 0) proj.data[p] = 255;
    }
    // A voxel covers about voxel * fx / depth pixels (depth of the box's middle voxel in the
    // list, at least 1 m); dilate by that (at 1/scale) plus one.
    const double depth = (cameras_[c].cam_from_world * centres_[centres_.size() / 2]).z();
    const int r = 1 + static_cast<int>(std::ceil(options_.voxel_m * cameras_[c].fx() / scale /
                                                 std::max(1.0, depth)));
    cv::dilate(proj, proj,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
    cv::Mat full;
    cv::resize(proj, full, mask.size(), 0, 0, cv::INTER_NEAREST);
    const int before = cv::countNonZero(mask);
    if (options_.close_px > 0) {
      const int k = 2 * options_.close_px + 1;
      cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                       cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    }
    cv::bitwise_and(mask, full, mask);
    if (options_.hole_fraction > 0) {
      SilhouetteOptions keep = options_.keep;
      keep.max_hole_fraction = options_.hole_fraction;
      cv::Mat kept;
      KeepPerformer(mask, keep, &kept);
      mask = kept;
    }
    removed[c] = before ? 1.0 - static_cast<double>(cv::countNonZero(mask)) / before : 0.0;
  }
  return removed;
}

bool FindHullBox(const std::vector<Camera>& cameras, const std::vector<cv::Mat>& masks,
                 const HullBoxOptions& options, int frame, HullBox* box, std::string* error) {
  options.Check();
  if (box == nullptr || error == nullptr) throw std::invalid_argument("FindHullBox: null output");
  HullConsistencyOptions coarse_options;
  coarse_options.voxel_m = options.coarse_voxel_m;
  coarse_options.mask_scale = options.mask_scale;
  const HullConsistency coarse(
      cameras, Eigen::AlignedBox3d(options.search_min_m, options.search_max_m), coarse_options);
  const std::vector<int> occ = coarse.Occupied(masks, static_cast<int>(cameras.size()));
  if (occ.empty()) {
    *error = "frame " + std::to_string(frame) + ": the silhouettes of all " +
             std::to_string(cameras.size()) + " views share no voxel";
    return false;
  }
  std::vector<double> xs, ys;
  double top = 0;
  for (int v : occ) {
    const Eigen::Vector3d p = coarse.VoxelCentre(v);
    xs.push_back(p.x());
    ys.push_back(p.y());
    top = std::max(top, p.z() + 0.5 * options.coarse_voxel_m);
  }
  std::nth_element(xs.begin(), xs.begin() + xs.size() / 2, xs.end());
  std::nth_element(ys.begin(), ys.begin() + ys.size() / 2, ys.end());
  const Eigen::Vector3d mid(xs[xs.size() / 2], ys[ys.size() / 2], 0);
  const Eigen::Vector3d half(options.half_width_m, options.half_width_m, 0);
  box->box = Eigen::AlignedBox3d(mid - half, mid + half + Eigen::Vector3d(0, 0, options.height_m));
  box->centre_xy_m = mid.head<2>();
  box->coarse_voxels = static_cast<int>(occ.size());
  box->top_m = top;
  return true;
}

}  // namespace mvcap
