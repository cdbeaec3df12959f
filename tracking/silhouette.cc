#include "tracking/silhouette.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace mvcap {
namespace {

constexpr double kRayleighMedian = 1.17741;  // median of a unit-sigma 2-D Rayleigh variable

cv::Mat Disk(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

}  // namespace

void SilhouetteOptions::Check() const {
  if (!(k_sigma > 0)) throw std::invalid_argument("SilhouetteOptions: k_sigma must be > 0");
  if (!(min_noise_sigma >= 0))
    throw std::invalid_argument("SilhouetteOptions: min_noise_sigma must be >= 0");
  if (!(shadow_min_brightness >= 0 && shadow_min_brightness < 1))
    throw std::invalid_argument("SilhouetteOptions: shadow_min_brightness must be in [0, 1)");
  if (!(prefilter_sigma_px >= 0))
    throw std::invalid_argument("SilhouetteOptions: prefilter_sigma_px must be >= 0");
  if (!(dark_background >= 0))
    throw std::invalid_argument("SilhouetteOptions: dark_background must be >= 0");
  if (!(shadow_chroma_factor > 0 && shadow_chroma_factor <= 1))
    throw std::invalid_argument("SilhouetteOptions: shadow_chroma_factor must be in (0, 1]");
  if (final_erode_px < 0) throw std::invalid_argument("SilhouetteOptions: final_erode_px must be >= 0");
  if (open_radius_px < 0 || close_radius_px < 0 || attach_margin_px < 0 || min_performer_px < 0)
    throw std::invalid_argument("SilhouetteOptions: radii, margins and sizes must be >= 0");
  if (!(min_component_fraction >= 0 && min_component_fraction <= 1))
    throw std::invalid_argument("SilhouetteOptions: min_component_fraction must be in [0, 1]");
  if (!(max_hole_fraction >= 0))
    throw std::invalid_argument("SilhouetteOptions: max_hole_fraction must be >= 0");
}

SilhouetteExtractor::SilhouetteExtractor(const BackgroundModel& background,
                                         const SilhouetteOptions& options)
    : options_(options) {
  options_.Check();
  if (background.empty() || background.mean_bgr.type() != CV_32FC3)
    throw std::invalid_argument("SilhouetteExtractor: empty or non-CV_32FC3 background");
  background_ = background.mean_bgr.clone();
  if (options_.prefilter_sigma_px > 0)
    cv::GaussianBlur(background_, background_, cv::Size(0, 0), options_.prefilter_sigma_px);
  inv_norm2_.create(background_.size(), CV_32F);
  const float dark2 = static_cast<float>(options_.dark_background * options_.dark_background);
  for (int r = 0; r < background_.rows; ++r) {
    const float* b = background_.ptr<float>(r);
    float* inv = inv_norm2_.ptr<float>(r);
    for (int c = 0; c < background_.cols; ++c) {
      const float n2 = b[3 * c] * b[3 * c] + b[3 * c + 1] * b[3 * c + 1] + b[3 * c + 2] * b[3 * c + 2];
      inv[c] = n2 > dark2 && n2 > 0 ? 1.0f / n2 : 0.0f;
    }
  }
}

cv::Mat SilhouetteExtractor::Prefilter(const cv::Mat& frame) const {
  if (options_.prefilter_sigma_px <= 0) return frame;
  cv::Mat out;
  cv::GaussianBlur(frame, out, cv::Size(0, 0), options_.prefilter_sigma_px);
  return out;
}

void SilhouetteExtractor::Classify(const cv::Mat& frame_in, cv::Mat* raw,
                                   SilhouetteStats* stats) const {
  if (frame_in.type() != CV_8UC3 || frame_in.size() != background_.size())
    throw std::invalid_argument("SilhouetteExtractor: frame must be CV_8UC3 of the background's size");
  const cv::Mat frame = Prefilter(frame_in);
  const int rows = frame.rows, cols = frame.cols;
  // Pass 1: chroma distance d and brightness ratio a per pixel; histogram of d for the noise.
  cv::Mat d_img(rows, cols, CV_32F), a_img(rows, cols, CV_32F);
  constexpr int kBins = 512;
  constexpr float kBinWidth = 0.125f;
  std::vector<int> hist(kBins + 1, 0);
  int hist_count = 0;
  for (int r = 0; r < rows; ++r) {
    const uchar* I = frame.ptr<uchar>(r);
    const float* B = background_.ptr<float>(r);
    const float* inv = inv_norm2_.ptr<float>(r);
    float* d = d_img.ptr<float>(r);
    float* a = a_img.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const float i0 = I[3 * c], i1 = I[3 * c + 1], i2 = I[3 * c + 2];
      const float b0 = B[3 * c], b1 = B[3 * c + 1], b2 = B[3 * c + 2];
      float alpha = 1.0f;
      if (inv[c] > 0) alpha = (i0 * b0 + i1 * b1 + i2 * b2) * inv[c];
      const float e0 = i0 - alpha * b0, e1 = i1 - alpha * b1, e2 = i2 - alpha * b2;
      const float dist = std::sqrt(e0 * e0 + e1 * e1 + e2 * e2);
      d[c] = dist;
      a[c] = alpha;
      if (((r | c) & 1) == 0) {
        ++hist[std::min(kBins, static_cast<int>(dist / kBinWidth))];
        ++hist_count;
      }
    }
  }
  int cum = 0, median_bin = 0;
  for (; median_bin <= kBins; ++median_bin) {
    cum += hist[median_bin];
    if (2 * cum >= hist_count) break;
  }
  const double sigma = std::max(options_.min_noise_sigma,
                                (median_bin + 0.5) * kBinWidth / kRayleighMedian);
  const float thr = static_cast<float>(options_.k_sigma * sigma);
  const float shadow_min = static_cast<float>(options_.shadow_min_brightness);
  const float thr_dark = static_cast<float>(options_.shadow_chroma_factor) * thr;
  // Pass 2: classify.
  raw->create(rows, cols, CV_8U);
  int fg_count = 0, shadow_count = 0;
  for (int r = 0; r < rows; ++r) {
    const float* d = d_img.ptr<float>(r);
    const float* a = a_img.ptr<float>(r);
    const float* inv = inv_norm2_.ptr<float>(r);
    uchar* out = raw->ptr<uchar>(r);
    for (int c = 0; c < cols; ++c) {
      bool fg;
      if (inv[c] > 0) {
        const float brightness_thr = thr * std::sqrt(inv[c]);  // noise in ratio units
        fg = d[c] > (a[c] < 1.0f ? thr_dark : thr) || a[c] < shadow_min ||
             a[c] > 1.0f + brightness_thr;
        if (!fg && a[c] < 1.0f - brightness_thr) ++shadow_count;
      } else {
        fg = d[c] > thr;
      }
      out[c] = fg ? 255 : 0;
      fg_count += fg;
    }
  }
  if (stats) {
    stats->noise_sigma = sigma;
    stats->chroma_threshold = thr;
    stats->raw_foreground_px = fg_count;
    stats->shadow_px = shadow_count;
  }
}

int KeepPerformer(const cv::Mat& mask, const SilhouetteOptions& options, cv::Mat* out,
                  int* num_components) {
  if (mask.type() != CV_8U) throw std::invalid_argument("KeepPerformer: mask must be CV_8U");
  cv::Mat labels, st, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, st, centroids, 8, CV_32S);
  if (num_components) *num_components = n - 1;
  out->create(mask.size(), CV_8U);
  out->setTo(0);
  int largest = -1, largest_area = 0;
  for (int i = 1; i < n; ++i) {
    const int area = st.at<int>(i, cv::CC_STAT_AREA);
    if (area > largest_area) largest_area = area, largest = i;
  }
  if (largest < 0 || largest_area < options.min_performer_px) return 0;
  const cv::Rect main_box(st.at<int>(largest, cv::CC_STAT_LEFT), st.at<int>(largest, cv::CC_STAT_TOP),
                          st.at<int>(largest, cv::CC_STAT_WIDTH),
                          st.at<int>(largest, cv::CC_STAT_HEIGHT));
  const int m = options.attach_margin_px;
  const cv::Rect grown(main_box.x - m, main_box.y - m, main_box.width + 2 * m,
                       main_box.height + 2 * m);
  std::vector<uchar> keep(n, 0);
  keep[largest] = 1;
  int kept = 1;
  for (int i = 1; i < n; ++i) {
    if (i == largest) continue;
    const int area = st.at<int>(i, cv::CC_STAT_AREA);
    const cv::Rect box(st.at<int>(i, cv::CC_STAT_LEFT), st.at<int>(i, cv::CC_STAT_TOP),
                       st.at<int>(i, cv::CC_STAT_WIDTH), st.at<int>(i, cv::CC_STAT_HEIGHT));
    if (area >= options.min_component_fraction * largest_area && (box & grown).area() > 0) {
      keep[i] = 1;
      ++kept;
    }
  }
  int kept_area = 0;
  for (int r = 0; r < mask.rows; ++r) {
    const int* l = labels.ptr<int>(r);
    uchar* o = out->ptr<uchar>(r);
    for (int c = 0; c < mask.cols; ++c)
      if (keep[l[c]]) o[c] = 255, ++kept_area;
  }
  // Fill small holes: background components (4-connected) not touching the border.
  if (options.max_hole_fraction > 0) {
    cv::Mat inverse = 255 - *out;
    cv::Mat hl, hst, hc;
    const int nh = cv::connectedComponentsWithStats(inverse, hl, hst, hc, 4, CV_32S);
    std::vector<uchar> fill(nh, 0);
    bool any = false;
    for (int i = 1; i < nh; ++i) {
      const int x = hst.at<int>(i, cv::CC_STAT_LEFT), y = hst.at<int>(i, cv::CC_STAT_TOP);
      const int w = hst.at<int>(i, cv::CC_STAT_WIDTH), h = hst.at<int>(i, cv::CC_STAT_HEIGHT);
      const bool border = x == 0 || y == 0 || x + w == mask.cols || y + h == mask.rows;
      if (!border && hst.at<int>(i, cv::CC_STAT_AREA) < options.max_hole_fraction * kept_area)
        fill[i] = 1, any = true;
    }
    if (any) {
      for (int r = 0; r < mask.rows; ++r) {
        const int* l = hl.ptr<int>(r);
        uchar* o = out->ptr<uchar>(r);
        for (int c = 0; c < mask.cols; ++c)
          if (fill[l[c]]) o[c] = 255;
      }
    }
  }
  return kept;
}

bool SilhouetteExtractor::Extract(const cv::Mat& frame, cv::Mat* mask,
                                  SilhouetteStats* stats) const {
  SilhouetteStats local;
  SilhouetteStats* s = stats ? stats : &local;
  *s = SilhouetteStats();
  cv::Mat raw;
  Classify(frame, &raw, s);
  if (options_.open_radius_px > 0)
    cv::morphologyEx(raw, raw, cv::MORPH_OPEN, Disk(options_.open_radius_px));
  if (options_.close_radius_px > 0)
    cv::morphologyEx(raw, raw, cv::MORPH_CLOSE, Disk(options_.close_radius_px));
  if (options_.final_erode_px > 0) cv::erode(raw, raw, Disk(options_.final_erode_px));
  s->kept_components = KeepPerformer(raw, options_, mask, &s->num_components);
  s->silhouette_px = cv::countNonZero(*mask);
  if (s->silhouette_px > 0) s->bbox = cv::boundingRect(*mask);
  return s->kept_components > 0;
}

double MaskIoU(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != CV_8U || b.type() != CV_8U)
    throw std::invalid_argument("MaskIoU: masks must be CV_8U of one size");
  int inter = 0, uni = 0;
  for (int r = 0; r < a.rows; ++r) {
    const uchar* pa = a.ptr<uchar>(r);
    const uchar* pb = b.ptr<uchar>(r);
    for (int c = 0; c < a.cols; ++c) {
      const bool x = pa[c] != 0, y = pb[c] != 0;
      inter += x && y;
      uni += x || y;
    }
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / uni;
}

}  // namespace mvcap
