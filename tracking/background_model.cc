#include "tracking/background_model.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace mvcap {
namespace {

// Median of |values| scaled to a Gaussian sigma (1.4826 * MAD about zero).
double RobustSigma(std::vector<float>* values) {
  if (values->empty()) return 0;
  auto mid = values->begin() + values->size() / 2;
  std::nth_element(values->begin(), mid, values->end());
  return 1.4826 * *mid;
}

}  // namespace

BackgroundModel BackgroundFromPlate(const cv::Mat& plate_bgr) {
  if (plate_bgr.empty() || plate_bgr.type() != CV_8UC3)
    throw std::invalid_argument("BackgroundFromPlate: need a non-empty CV_8UC3 image");
  BackgroundModel model;
  model.source = "plate";
  plate_bgr.convertTo(model.mean_bgr, CV_32FC3);
  // Noise: residual against a 3x3 box blur; for white noise the residual sigma is
  // sigma * sqrt(1 - 2/9 + 1/9) = sigma * sqrt(8/9).
  cv::Mat blurred;
  cv::blur(model.mean_bgr, blurred, cv::Size(3, 3));
  cv::Mat residual = model.mean_bgr - blurred;
  std::vector<float> samples;
  samples.reserve(residual.total() * 3 / 16 + 3);
  for (int r = 1; r + 1 < residual.rows; r += 4) {
    const float* p = residual.ptr<float>(r);
    for (int c = 1; c + 1 < residual.cols; c += 4)
      for (int k = 0; k < 3; ++k) samples.push_back(std::abs(p[3 * c + k]));
  }
  model.noise_sigma = RobustSigma(&samples) / std::sqrt(8.0 / 9.0);
  return model;
}

BackgroundModel BackgroundFromMedian(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw std::invalid_argument("BackgroundFromMedian: no frames");
  const cv::Size size = frames[0].size();
  for (const cv::Mat& f : frames)
    if (f.size() != size || f.type() != CV_8UC3 || f.empty())
      throw std::invalid_argument("BackgroundFromMedian: frames must be CV_8UC3 of one size");
  BackgroundModel model;
  model.source = "median";
  model.mean_bgr.create(size, CV_32FC3);
  const int n = static_cast<int>(frames.size());
  std::vector<float> spread;
  spread.reserve(size.area() / 16 * 3 + 3);
  std::vector<uchar> v(n);
  for (int r = 0; r < size.height; ++r) {
    float* out = model.mean_bgr.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) {
      for (int k = 0; k < 3; ++k) {
        for (int i = 0; i < n; ++i) v[i] = frames[i].ptr<uchar>(r)[3 * c + k];
        auto mid = v.begin() + n / 2;
        std::nth_element(v.begin(), mid, v.end());
        float med = *mid;
        if (n % 2 == 0) med = 0.5f * (med + *std::max_element(v.begin(), mid));
        out[3 * c + k] = med;
        if (n >= 3 && (r % 4) == 0 && (c % 4) == 0) {
          // Spread of the samples about the median (MAD) estimates the per-frame noise.
          std::vector<float> dev(n);
          for (int i = 0; i < n; ++i) dev[i] = std::abs(frames[i].ptr<uchar>(r)[3 * c + k] - med);
          auto m2 = dev.begin() + n / 2;
          std::nth_element(dev.begin(), m2, dev.end());
          spread.push_back(*m2);
        }
      }
    }
  }
  model.noise_sigma = RobustSigma(&spread);
  return model;
}

}  // namespace mvcap
