#include "tracking/silhouette.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace mvcap {
namespace {

// Per pixel of `frame_bgr` (CV_8UC3): the normalized cross-correlation of its luminance with
// `background_luma` (CV_32F, same size) over a `win` window; 0 where either is flat.
void FrameBackgroundNcc(const cv::Mat& frame_bgr, const cv::Mat& background_luma, cv::Size win,
                        cv::Mat* ncc) {
  cv::Mat y;
  cv::Mat f32;
  frame_bgr.convertTo(f32, CV_32FC3);
  cv::transform(f32, y, cv::Matx13f(0.114f, 0.587f, 0.299f));
  const cv::Mat& b = background_luma;
  cv::Mat my, mb, myy, mbb, myb;
  const auto box = [&](const cv::Mat& in, cv::Mat* out) {
    cv::boxFilter(in, *out, CV_32F, win, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  };
  box(y, &my), box(b, &mb), box(y.mul(y), &myy), box(b.mul(b), &mbb), box(y.mul(b), &myb);
  ncc->create(y.size(), CV_32F);
  for (int r = 0; r < y.rows; ++r) {
    const float *a = my.ptr<float>(r), *c = mb.ptr<float>(r), *aa = myy.ptr<float>(r),
                *cc = mbb.ptr<float>(r), *ac = myb.ptr<float>(r);
    float* out = ncc->ptr<float>(r);
    for (int x = 0; x < y.cols; ++x) {
      const float vy = aa[x] - a[x] * a[x], vb = cc[x] - c[x] * c[x], cov = ac[x] - a[x] * c[x];
      out[x] = vy > 1e-3f && vb > 1e-3f ? cov / std::sqrt(vy * vb) : 0.0f;
    }
  }
}

// Per pixel: the variance of `luma` over a (2 r + 1)^2 window, grey levels^2 (zeros when
// r == 0).
cv::Mat LocalVariance(const cv::Mat& luma, int r) {
  if (r <= 0) return cv::Mat::zeros(luma.size(), CV_32F);
  const cv::Size win(2 * r + 1, 2 * r + 1);
  cv::Mat mean, mean2;
  cv::boxFilter(luma, mean, CV_32F, win, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  cv::boxFilter(luma.mul(luma), mean2, CV_32F, win, cv::Point(-1, -1), true, cv::BORDER_REPLICATE);
  return cv::max(mean2 - mean.mul(mean), 0.0);
}

constexpr double kRayleighMedian = 1.17741;  // median of a unit-sigma 2-D Rayleigh variable

// Luminance (Rec. 601) of a BGR image (CV_8UC3 or CV_32FC3), CV_32F.
cv::Mat Luma(const cv::Mat& bgr) {
  cv::Mat f, y;
  bgr.convertTo(f, CV_32FC3);
  cv::transform(f, y, cv::Matx13f(0.114f, 0.587f, 0.299f));
  return y;
}

// Per-thread work images, reused from frame to frame: allocating them anew for every frame
// costs more (page faults) than the arithmetic on them.
struct Scratch {
  cv::Mat d, a, w, q, ws, qs, qm, h, sh, sw, raw, ratio, chroma, fg, blocks, ncc;  // Classify
  cv::Mat inner, outer, inv_inner, f32, w32, w3, fw, fs, wsum, dist, label_in, label_out,
      out;  // Refine
  std::vector<int> where_in, where_out;
};
Scratch& GetScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// The region of a label image (CV_8U) near the performer: the bounding box of the 8x8 blocks
// that are mostly kForeground (noise specks are not), grown by half its size for limbs the
// colour test missed (arms stretched out span about the body height), clipped to the image.
// Empty when no block is mostly foreground. `fg` and `blocks` are work images.
cv::Rect PerformerRegion(const cv::Mat& raw, cv::Mat* fg, cv::Mat* blocks) {
  const int rows = raw.rows, cols = raw.cols;
  cv::compare(raw, PixelClasses::kForeground, *fg, cv::CMP_EQ);
  cv::resize(*fg, *blocks, cv::Size(std::max(1, cols / 8), std::max(1, rows / 8)), 0, 0,
             cv::INTER_AREA);
  cv::threshold(*blocks, *blocks, 127, 255, cv::THRESH_BINARY);
  const cv::Rect b = cv::boundingRect(*blocks);
  if (b.area() <= 0) return cv::Rect();
  const double sx = static_cast<double>(cols) / blocks->cols;
  const double sy = static_cast<double>(rows) / blocks->rows;
  const int m = static_cast<int>(0.5 * std::max(b.width * sx, b.height * sy)) + 8;
  return cv::Rect(static_cast<int>(b.x * sx) - m, static_cast<int>(b.y * sy) - m,
                  static_cast<int>(b.width * sx) + 2 * m, static_cast<int>(b.height * sy) + 2 * m) &
         cv::Rect(0, 0, cols, rows);
}

// Label of a tinted-shadow candidate between the colour test and the texture test.
constexpr uint8_t kTintedCandidate = 64;

cv::Mat Disk(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

}  // namespace

void FloorShadowOptions::Check() const {
  if (!(ratio_tolerance >= 0) || !(noise_sigmas >= 0) || !(max_relative_chroma >= 0))
    throw std::invalid_argument(
        "FloorShadowOptions: ratio_tolerance, noise_sigmas and max_relative_chroma must be >= 0");
  if (min_votes < 1) throw std::invalid_argument("FloorShadowOptions: min_votes must be >= 1");
  if (!(darkest_shadow_ratio >= 0 && darkest_shadow_ratio < 1))
    throw std::invalid_argument("FloorShadowOptions: darkest_shadow_ratio must be in [0, 1)");
  if (!(max_dark_hue_shift >= 0))
    throw std::invalid_argument("FloorShadowOptions: max_dark_hue_shift must be >= 0");
  if (!(max_floor_distance_m > 0) || grid_step_px < 1)
    throw std::invalid_argument(
        "FloorShadowOptions: max_floor_distance_m must be > 0, grid_step_px >= 1");
}

void SilhouetteOptions::Check() const {
  floor_shadow.Check();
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
  if (!(shadow_ncc_min >= -1 && shadow_ncc_min <= 1) ||
      !(shadow_ncc_covered >= -1 && shadow_ncc_covered <= shadow_ncc_min))
    throw std::invalid_argument(
        "SilhouetteOptions: need -1 <= shadow_ncc_covered <= shadow_ncc_min <= 1");
  if (!(shadow_max_tint >= 0 && shadow_max_tint < 1) || !(shadow_plate_texture_factor >= 0))
    throw std::invalid_argument(
        "SilhouetteOptions: shadow_max_tint must be in [0, 1), shadow_plate_texture_factor >= 0");
  if (shadow_texture_radius_px < 0 || !(shadow_texture_factor > 0))
    throw std::invalid_argument(
        "SilhouetteOptions: shadow_texture_radius_px must be >= 0, shadow_texture_factor > 0");
  if (refine_band_px < 0 || !(refine_chroma_weight >= 0) || !(refine_min_contrast_sigma >= 0))
    throw std::invalid_argument(
        "SilhouetteOptions: refine_band_px, refine_chroma_weight, refine_min_contrast_sigma must "
        "be >= 0");
  if (final_erode_px < 0)
    throw std::invalid_argument("SilhouetteOptions: final_erode_px must be >= 0");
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
      const float n2 =
          b[3 * c] * b[3 * c] + b[3 * c + 1] * b[3 * c + 1] + b[3 * c + 2] * b[3 * c + 2];
      inv[c] = n2 > dark2 && n2 > 0 ? 1.0f / n2 : 0.0f;
    }
  }
  luma_ = Luma(background_);
  inv_luma_ = 1.0 / cv::max(luma_, 1.0);
  luma2_ = luma_.mul(luma_);
  plate_var_ = LocalVariance(luma_, options_.shadow_texture_radius_px);
}

cv::Mat SilhouetteExtractor::Prefilter(const cv::Mat& frame) const {
  if (options_.prefilter_sigma_px <= 0) return frame;
  cv::Mat out;
  cv::GaussianBlur(frame, out, cv::Size(0, 0), options_.prefilter_sigma_px);
  return out;
}

void SilhouetteExtractor::Classify(const cv::Mat& frame_in, cv::Mat* raw,
                                   SilhouetteStats* stats) const {
  cv::Mat ratio, chroma;
  ClassifyImpl(frame_in, raw, &ratio, &chroma, stats);
  cv::threshold(*raw, *raw, 200, 255, cv::THRESH_BINARY);  // 0, 128 (shadow) -> 0; 255 stays
}

void SilhouetteExtractor::ClassifyPixels(const cv::Mat& frame, PixelClasses* classes) const {
  Scratch& sc = GetScratch();
  ClassifyImpl(frame, &sc.raw, &sc.ratio, &sc.chroma, &classes->stats, &classes->region);
  sc.raw.copyTo(classes->labels);
  sc.ratio.copyTo(classes->ratio);
  const int rows = frame.rows, cols = frame.cols;
  classes->chroma.create(rows, cols, CV_32F);
  classes->ratio_noise.create(rows, cols, CV_32F);
  const float sigma = static_cast<float>(classes->stats.noise_sigma);
  for (int r = 0; r < rows; ++r) {
    const float* d = sc.chroma.ptr<float>(r);
    const float* inv = inv_norm2_.ptr<float>(r);
    float* rel = classes->chroma.ptr<float>(r);
    float* noise = classes->ratio_noise.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const float inv_norm = std::sqrt(inv[c]);
      rel[c] = inv[c] > 0 ? d[c] * inv_norm : 1e3f;
      noise[c] = inv[c] > 0 ? sigma * inv_norm : 1e3f;
    }
  }
}

double SilhouetteExtractor::ChromaAndRatio(const cv::Mat& frame, cv::Mat* chroma,
                                           cv::Mat* ratio) const {
  const int rows = frame.rows, cols = frame.cols;
  chroma->create(rows, cols, CV_32F);
  ratio->create(rows, cols, CV_32F);
  constexpr int kBins = 512;
  constexpr float kBinWidth = 0.125f;
  std::vector<int> hist(kBins + 1, 0);
  int hist_count = 0;
  for (int r = 0; r < rows; ++r) {
    const uchar* I = frame.ptr<uchar>(r);
    const float* B = background_.ptr<float>(r);
    const float* inv = inv_norm2_.ptr<float>(r);
    float* d = chroma->ptr<float>(r);
    float* a = ratio->ptr<float>(r);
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
  return std::max(options_.min_noise_sigma, (median_bin + 0.5) * kBinWidth / kRayleighMedian);
}

void SilhouetteExtractor::LabelByColour(const cv::Mat& chroma, const cv::Mat& ratio, double sigma,
                                        cv::Mat* raw) const {
  const int rows = chroma.rows, cols = chroma.cols;
  const float thr = static_cast<float>(options_.k_sigma * sigma);
  const float shadow_min = static_cast<float>(options_.shadow_min_brightness);
  const float thr_dark = static_cast<float>(options_.shadow_chroma_factor) * thr;
  const bool tint_on = options_.shadow_max_tint > 0 && options_.shadow_texture_radius_px > 0;
  const float max_tint2 = static_cast<float>(options_.shadow_max_tint * options_.shadow_max_tint);
  const float plate_texture_thr = PlateTextureThreshold(sigma);
  raw->create(rows, cols, CV_8U);
  for (int r = 0; r < rows; ++r) {
    const float* d = chroma.ptr<float>(r);
    const float* a = ratio.ptr<float>(r);
    const float* inv = inv_norm2_.ptr<float>(r);
    const float* tex = plate_var_.ptr<float>(r);
    uchar* out = raw->ptr<uchar>(r);
    for (int c = 0; c < cols; ++c) {
      uchar v = 0;
      if (inv[c] > 0) {
        const float brightness_thr = thr * std::sqrt(inv[c]);  // noise in ratio units
        const bool fg = d[c] > (a[c] < 1.0f ? thr_dark : thr) || a[c] < shadow_min ||
                        a[c] > 1.0f + brightness_thr;
        // A tinted shadow: darker, a moderate relative colour change, a textured background.
        const bool tinted = fg && tint_on && a[c] >= shadow_min && a[c] < 1.0f - brightness_thr &&
                            d[c] * d[c] * inv[c] < max_tint2 && tex[c] > plate_texture_thr;
        v = tinted                         ? kTintedCandidate
            : fg                           ? PixelClasses::kForeground
            : a[c] < 1.0f - brightness_thr ? PixelClasses::kShadow
                                           : 0;
      } else {
        v = d[c] > thr ? PixelClasses::kForeground : 0;
      }
      out[c] = v;
    }
  }
}

float SilhouetteExtractor::PlateTextureThreshold(double sigma) const {
  return static_cast<float>(options_.shadow_plate_texture_factor * sigma * sigma);
}

void SilhouetteExtractor::RatioHighPass(const cv::Mat& frame, const cv::Rect& roi,
                                        const cv::Mat& raw, cv::Mat* weight,
                                        cv::Mat* energy) const {
  Scratch& sc = GetScratch();
  const int tr = options_.shadow_texture_radius_px;
  const cv::Mat rawv = raw(roi), framev = frame(roi), invv = inv_norm2_(roi);
  const int rr = roi.height, cc = roi.width;
  weight->create(rr, cc, CV_32F);
  sc.q.create(rr, cc, CV_32F);
  cv::Mat &w = *weight, &q = sc.q;
  const cv::Mat inv_lumav = inv_luma_(roi);
  for (int r = 0; r < rr; ++r) {
    const uchar* out = rawv.ptr<uchar>(r);
    const uchar* I = framev.ptr<uchar>(r);
    const float *iyb = inv_lumav.ptr<float>(r), *inv = invv.ptr<float>(r);
    float *pw = w.ptr<float>(r), *pq = q.ptr<float>(r);
    for (int c = 0; c < cc; ++c) {
      const float use = out[c] != PixelClasses::kForeground && inv[c] > 0 ? 1.0f : 0.0f;
      const float yi = 0.114f * I[3 * c] + 0.587f * I[3 * c + 1] + 0.299f * I[3 * c + 2];
      pw[c] = use;
      pq[c] = use * yi * iyb[c];
    }
  }
  // Two smoothings of the ratio: a Gaussian over the candidate pixels (normalized
  // convolution: foreground pixels left out), and the 5x5 median of the ratio with the
  // foreground filled by that Gaussian. A texture survives both high-passes; a shadow's hard
  // edge survives only the Gaussian's (a median keeps steps and monotone ramps), so the
  // residual is the smaller of the two.
  cv::Mat &ws = sc.ws, &qs = sc.qs;
  const double smooth_sigma = 0.5 * (2 * tr + 1) / 2.0;
  cv::GaussianBlur(w, ws, cv::Size(0, 0), smooth_sigma);
  cv::GaussianBlur(q, qs, cv::Size(0, 0), smooth_sigma);  // q is already multiplied by w
  for (int r = 0; r < rr; ++r) {
    const float* pw = w.ptr<float>(r);
    const float* pws = ws.ptr<float>(r);
    float* pqs = qs.ptr<float>(r);
    float* pq = q.ptr<float>(r);
    for (int c = 0; c < cc; ++c) {
      const float smooth = pws[c] > 1e-3f ? pqs[c] / std::max(pws[c], 1e-3f) : 1.0f;
      pqs[c] = smooth;
      pq[c] = pw[c] > 0 ? pq[c] : smooth;
    }
  }
  cv::medianBlur(q, sc.qm, 5);
  energy->create(rr, cc, CV_32F);
  for (int r = 0; r < rr; ++r) {
    const float *pw = w.ptr<float>(r), *pq = q.ptr<float>(r), *pqs = qs.ptr<float>(r),
                *pqm = sc.qm.ptr<float>(r);
    float* ph = energy->ptr<float>(r);
    for (int c = 0; c < cc; ++c) {
      const float eg = pq[c] - pqs[c], em = pq[c] - pqm[c];
      ph[c] = pw[c] * std::min(eg * eg, em * em);
    }
  }
}

void SilhouetteExtractor::RejectTexturedShadows(const cv::Mat& frame, const cv::Mat& ratio,
                                                double sigma, const cv::Rect& roi,
                                                cv::Mat* raw) const {
  Scratch& sc = GetScratch();
  const int tr = options_.shadow_texture_radius_px;
  RatioHighPass(frame, roi, *raw, &sc.w, &sc.h);
  const cv::Size win(2 * tr + 1, 2 * tr + 1);
  cv::Mat &sh = sc.sh, &sw = sc.sw;
  cv::boxFilter(sc.h, sh, CV_32F, win, cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
  cv::boxFilter(sc.w, sw, CV_32F, win, cv::Point(-1, -1), false, cv::BORDER_REPLICATE);
  const float factor = static_cast<float>(options_.shadow_texture_factor * sigma * sigma);
  const float min_count = 0.5f * win.area();
  // Over a textured background the normalized cross-correlation of frame and background
  // luminance in the window decides: a shadow keeps the texture (NCC near 1), a performer
  // does not (near 0).
  FrameBackgroundNcc(frame(roi), luma_(roi), win, &sc.ncc);
  cv::Mat rawv = (*raw)(roi);
  const cv::Mat av = ratio(roi), tex = plate_var_(roi), luma2v = luma2_(roi);
  const float plate_texture_thr = PlateTextureThreshold(sigma);
  const float ncc_min = static_cast<float>(options_.shadow_ncc_min);
  const float ncc_covered = static_cast<float>(options_.shadow_ncc_covered);
  for (int r = 0; r < roi.height; ++r) {
    uchar* out = rawv.ptr<uchar>(r);
    const float *n = sw.ptr<float>(r), *v = sh.ptr<float>(r), *yb2 = luma2v.ptr<float>(r);
    const float *a = av.ptr<float>(r), *ncc = sc.ncc.ptr<float>(r), *pv = tex.ptr<float>(r);
    for (int c = 0; c < roi.width; ++c) {
      // Candidates: every pixel darker than the background that passed the colour test
      // (skin a little darker than the floor is not beyond the noise in brightness), and
      // the tinted-shadow candidates.
      const bool cand = out[c] == PixelClasses::kShadow || out[c] == kTintedCandidate ||
                        (out[c] == 0 && a[c] < 1.0f);
      if (!cand) continue;
      // The background's texture shows through, darkened: evidence of a shadow that
      // overrules the ratio test (and the chroma shift of a tinted candidate).
      const bool textured = ncc_min < 1 && pv[c] > plate_texture_thr;
      const bool keeps_texture = textured && ncc[c] >= ncc_min;
      // The background's texture is gone: something covers it.
      if (textured && ncc[c] < ncc_covered) {
        out[c] = PixelClasses::kForeground;
        continue;
      }
      if (out[c] == kTintedCandidate) {
        out[c] = keeps_texture ? PixelClasses::kShadow : PixelClasses::kForeground;
        continue;
      }
      // Variance of the ratio's high-pass in grey levels of the background's luminance.
      const bool texture = n[c] >= min_count && v[c] * yb2[c] > factor * n[c];
      if (texture && !keeps_texture) out[c] = PixelClasses::kForeground;
    }
  }
}

void SilhouetteExtractor::ClassifyImpl(const cv::Mat& frame_in, cv::Mat* raw, cv::Mat* ratio,
                                       cv::Mat* chroma, SilhouetteStats* stats,
                                       cv::Rect* region) const {
  if (frame_in.type() != CV_8UC3 || frame_in.size() != background_.size())
    throw std::invalid_argument(
        "SilhouetteExtractor: frame must be CV_8UC3 of the background's size");
  const cv::Mat frame = Prefilter(frame_in);
  const int rows = frame.rows, cols = frame.cols;
  Scratch& sc = GetScratch();
  const double sigma = ChromaAndRatio(frame, &sc.d, &sc.a);
  LabelByColour(sc.d, sc.a, sigma, raw);
  // The texture test of the shadow candidates. A cast shadow multiplies the background by a
  // smooth factor, so the luminance ratio q = Y / Y_background is smooth in a shadow; over a
  // foreground that copies the background's chroma it carries the background's texture.
  // Only near the performer, and pixels already foreground are left out of its filters, so
  // the performer's own pixels do not make their neighbours fail the test.
  const bool texture_test = options_.shadow_texture_radius_px > 0;
  const cv::Rect roi = texture_test ? PerformerRegion(*raw, &sc.fg, &sc.blocks) : cv::Rect();
  if (texture_test && roi.area() > 0) RejectTexturedShadows(frame, sc.a, sigma, roi, raw);
  // Tinted shadows the texture test did not reject are shadows.
  raw->setTo(PixelClasses::kShadow, *raw == kTintedCandidate);
  *ratio = sc.a;
  *chroma = sc.d;
  if (region) *region = texture_test ? roi : cv::Rect(0, 0, cols, rows);
  if (stats) {
    cv::compare(*raw, PixelClasses::kShadow, sc.fg, cv::CMP_EQ);
    stats->shadow_px = cv::countNonZero(sc.fg);
    cv::compare(*raw, PixelClasses::kForeground, sc.fg, cv::CMP_EQ);
    stats->raw_foreground_px = cv::countNonZero(sc.fg);
    stats->noise_sigma = sigma;
    stats->chroma_threshold = static_cast<float>(options_.k_sigma * sigma);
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
  const cv::Rect main_box(
      st.at<int>(largest, cv::CC_STAT_LEFT), st.at<int>(largest, cv::CC_STAT_TOP),
      st.at<int>(largest, cv::CC_STAT_WIDTH), st.at<int>(largest, cv::CC_STAT_HEIGHT));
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
  Scratch& sc = GetScratch();
  cv::Mat& raw = sc.raw;
  cv::Mat& ratio = sc.ratio;
  ClassifyImpl(frame, &raw, &ratio, &sc.chroma, s);
  cv::threshold(raw, raw, 200, 255, cv::THRESH_BINARY);  // 0, 128 (shadow) -> 0; 255 stays
  return SegmentForeground(frame, ratio, mask, s);
}

bool SilhouetteExtractor::Segment(const cv::Mat& frame, const PixelClasses& classes, cv::Mat* mask,
                                  SilhouetteStats* stats) const {
  if (classes.labels.size() != frame.size() || classes.ratio.size() != frame.size())
    throw std::invalid_argument("SilhouetteExtractor::Segment: classes of another size");
  SilhouetteStats local;
  SilhouetteStats* s = stats ? stats : &local;
  *s = classes.stats;
  Scratch& sc = GetScratch();
  cv::compare(classes.labels, PixelClasses::kForeground, sc.raw, cv::CMP_EQ);
  s->raw_foreground_px = cv::countNonZero(sc.raw);
  return SegmentForeground(frame, classes.ratio, mask, s);
}

bool SilhouetteExtractor::SegmentForeground(const cv::Mat& frame, const cv::Mat& ratio,
                                            cv::Mat* mask, SilhouetteStats* s) const {
  cv::Mat& raw = GetScratch().raw;
  if (options_.open_radius_px > 0)
    cv::morphologyEx(raw, raw, cv::MORPH_OPEN, Disk(options_.open_radius_px));
  if (options_.close_radius_px > 0)
    cv::morphologyEx(raw, raw, cv::MORPH_CLOSE, Disk(options_.close_radius_px));
  if (options_.final_erode_px > 0) cv::erode(raw, raw, Disk(options_.final_erode_px));
  s->kept_components = KeepPerformer(raw, options_, mask, &s->num_components);
  if (s->kept_components > 0 && options_.refine_band_px > 0)
    RefineBoundary(Prefilter(frame), ratio, s->noise_sigma, mask);
  s->silhouette_px = cv::countNonZero(*mask);
  if (s->silhouette_px > 0) s->bbox = cv::boundingRect(*mask);
  return s->kept_components > 0;
}

void SilhouetteExtractor::RefineBoundary(const cv::Mat& frame_full, const cv::Mat& ratio_full,
                                         double sigma, cv::Mat* mask_full) const {
  const int band = options_.refine_band_px;
  // Work inside the mask's bounding box grown by the band, the smoothing and a margin.
  const int margin = 2 * band + 4;
  const cv::Rect box = cv::boundingRect(*mask_full);
  const cv::Rect roi =
      cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
      cv::Rect(0, 0, mask_full->cols, mask_full->rows);
  if (roi.area() == 0) return;
  const cv::Mat frame = frame_full(roi), ratio = ratio_full(roi), bg = background_(roi);
  cv::Mat mask = (*mask_full)(roi);
  Scratch& sc = GetScratch();
  cv::erode(mask, sc.inner, Disk(band));
  cv::dilate(mask, sc.outer, Disk(band));
  const cv::Mat &inner = sc.inner, &outer = sc.outer;
  // Local foreground colour: the frame smoothed over the inner mask only.
  frame.convertTo(sc.f32, CV_32FC3);
  inner.convertTo(sc.w32, CV_32F, 1.0 / 255);
  cv::merge(std::vector<cv::Mat>{sc.w32, sc.w32, sc.w32}, sc.w3);
  cv::multiply(sc.f32, sc.w3, sc.fw);
  cv::GaussianBlur(sc.fw, sc.fs, cv::Size(0, 0), 1.0);
  cv::GaussianBlur(sc.w32, sc.wsum, cv::Size(0, 0), 1.0);
  // Nearest inner pixel and nearest outer-background pixel of every pixel (labels of zeros).
  cv::bitwise_not(inner, sc.inv_inner);
  cv::distanceTransform(sc.inv_inner, sc.dist, sc.label_in, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  cv::distanceTransform(outer, sc.dist, sc.label_out, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  const int rows = mask.rows, cols = mask.cols;
  std::vector<int>& where_in = sc.where_in;
  std::vector<int>& where_out = sc.where_out;
  where_in.assign(rows * cols + 1, -1);
  where_out.assign(rows * cols + 1, -1);
  int n_in = 0, n_out = 0;
  for (int r = 0; r < rows; ++r) {
    const uchar* pi = inner.ptr<uchar>(r);
    const uchar* po = outer.ptr<uchar>(r);
    const int* li = sc.label_in.ptr<int>(r);
    const int* lo = sc.label_out.ptr<int>(r);
    for (int c = 0; c < cols; ++c) {
      if (pi[c] && li[c] >= 0 && li[c] <= rows * cols) where_in[li[c]] = r * cols + c, ++n_in;
      if (!po[c] && lo[c] >= 0 && lo[c] <= rows * cols) where_out[lo[c]] = r * cols + c, ++n_out;
    }
  }
  if (n_in == 0 || n_out == 0) return;
  const float wc = static_cast<float>(options_.refine_chroma_weight);
  const float min_contrast2 =
      static_cast<float>(std::pow(options_.refine_min_contrast_sigma * sigma, 2));
  // The background's darkening outside the mask, as deep as the multi-view floor test accepts a
  // shadow (a pixel left outside is background or shadow by that decision).
  const float shadow_min = static_cast<float>(
      std::min(options_.shadow_min_brightness, options_.floor_shadow.darkest_shadow_ratio));
  // Weighted luma/chroma coordinates of a BGR difference.
  auto to_ycc = [wc](float b, float g, float r, float* y) {
    const float l = 0.114f * b + 0.587f * g + 0.299f * r;
    y[0] = l, y[1] = wc * (b - l), y[2] = wc * (r - l);
  };
  mask.copyTo(sc.out);
  for (int r = 0; r < rows; ++r) {
    const uchar* pi = inner.ptr<uchar>(r);
    const uchar* po = outer.ptr<uchar>(r);
    const int* li = sc.label_in.ptr<int>(r);
    const int* lo = sc.label_out.ptr<int>(r);
    const float* I = sc.f32.ptr<float>(r);
    const float* B = bg.ptr<float>(r);
    uchar* o = sc.out.ptr<uchar>(r);
    for (int c = 0; c < cols; ++c) {
      if (pi[c] || !po[c]) continue;  // not in the band
      const int ki = li[c] >= 0 && li[c] <= rows * cols ? where_in[li[c]] : -1;
      const int ko = lo[c] >= 0 && lo[c] <= rows * cols ? where_out[lo[c]] : -1;
      if (ki < 0 || ko < 0) continue;
      const int ri = ki / cols, ci = ki % cols;
      const float wsum = sc.wsum.at<float>(ri, ci);
      if (!(wsum > 1e-3f)) continue;
      const cv::Vec3f F = sc.fs.at<cv::Vec3f>(ri, ci) / wsum;
      const float a = std::min(1.0f, std::max(shadow_min, ratio.at<float>(ko / cols, ko % cols)));
      float fb[3], ib[3];
      to_ycc(F[0] - a * B[3 * c], F[1] - a * B[3 * c + 1], F[2] - a * B[3 * c + 2], fb);
      to_ycc(I[3 * c] - a * B[3 * c], I[3 * c + 1] - a * B[3 * c + 1],
             I[3 * c + 2] - a * B[3 * c + 2], ib);
      const float contrast2 = fb[0] * fb[0] + fb[1] * fb[1] + fb[2] * fb[2];
      if (contrast2 < min_contrast2) continue;
      const float alpha = (ib[0] * fb[0] + ib[1] * fb[1] + ib[2] * fb[2]) / contrast2;
      o[c] = alpha > 0.5f ? 255 : 0;
    }
  }
  sc.out.copyTo(mask);  // writes through into *mask_full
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
