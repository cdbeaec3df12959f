#include "render/sensor_noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "render/procedural.h"

namespace mvcap {
namespace {

TEST(StandardNormalFromBits, TableHasUnitVarianceAndZeroMean) {
  constexpr double kMeanTol = 1e-6, kVarTol = 2e-3;  // truncation at 4.17 sigma loses ~1e-3
  double sum = 0, sum2 = 0, sum4 = 0;
  for (int i = 0; i < 65536; ++i) {
    const double z = StandardNormalFromBits(static_cast<uint16_t>(i));
    sum += z;
    sum2 += z * z;
    sum4 += z * z * z * z;
  }
  EXPECT_NEAR(sum / 65536, 0.0, kMeanTol);
  EXPECT_NEAR(sum2 / 65536, 1.0, kVarTol);
  EXPECT_NEAR(sum4 / 65536, 3.0, 0.05);                      // Gaussian kurtosis
  EXPECT_NEAR(StandardNormalFromBits(49151), 0.6745, 1e-3);  // upper quartile
}

TEST(ApplySensorNoise, SigmaMatchesAndNeighboursAreUncorrelated) {
  constexpr double kRelTol = 0.10;
  constexpr double kMaxCorrelation = 0.02;
  const cv::Mat flat(240, 320, CV_32FC3, cv::Scalar(80.4, 120.6, 160.5));
  for (double sigma : {0.5, 2.0, 8.0}) {
    cv::Mat noisy = ApplySensorNoise(flat, sigma, 123);
    cv::Mat diff;
    noisy.convertTo(diff, CV_64FC3);
    diff -= cv::Scalar(80.4, 120.6, 160.5);
    cv::Scalar mean, stddev;
    cv::meanStdDev(diff.reshape(1), mean, stddev);
    // Rounding adds variance 1/12.
    EXPECT_NEAR(stddev[0], std::sqrt(sigma * sigma + 1.0 / 12), kRelTol * sigma) << sigma;
    // Horizontal neighbours, same channel.
    const cv::Mat a = diff.reshape(1).colRange(0, diff.cols * 3 - 3);
    const cv::Mat b = diff.reshape(1).colRange(3, diff.cols * 3);
    const double corr = (a.dot(b) / a.total() - mean[0] * mean[0]) / (stddev[0] * stddev[0]);
    EXPECT_LT(std::abs(corr), kMaxCorrelation) << sigma;
  }
}

TEST(ApplySensorNoise, SeedDeterminesNoise) {
  const cv::Mat flat(64, 64, CV_32FC3, cv::Scalar::all(100));
  EXPECT_EQ(cv::norm(ApplySensorNoise(flat, 2, 1), ApplySensorNoise(flat, 2, 1), cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(ApplySensorNoise(flat, 2, 1), ApplySensorNoise(flat, 2, 2), cv::NORM_L1), 0);
  const cv::Mat grey(64, 64, CV_32FC1, cv::Scalar(300));
  EXPECT_EQ(
      cv::norm(ApplySensorNoise(grey, 2, 1), cv::Mat(64, 64, CV_8U, cv::Scalar(255)), cv::NORM_INF),
      0);  // saturates
  EXPECT_THROW(ApplySensorNoise(cv::Mat(4, 4, CV_8UC3), 2, 1), std::invalid_argument);
  EXPECT_THROW(ApplySensorNoise(flat, -1, 1), std::invalid_argument);
}

}  // namespace
}  // namespace mvcap
