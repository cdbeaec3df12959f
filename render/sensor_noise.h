#pragma once
/// Sensor noise and quantization: noise-free radiance (grey levels) to an 8-bit image.

#include <cstdint>
#include <opencv2/core/mat.hpp>

namespace mvcap {

/// Adds seeded Gaussian noise (standard deviation `sigma` grey levels, independent per pixel and
/// channel) to `radiance` (CV_32FC1 or CV_32FC3, grey levels on the 0..255 scale, any values)
/// and rounds to 8 bits with saturation (cv::saturate_cast). Returns CV_8UC1 / CV_8UC3 of the
/// same size. sigma = 0 gives the rounded radiance. Noise values are normal quantiles of 16
/// hashed bits each (StandardNormalFromBits, |z| <= 4.17). The noise of element i (row-major,
/// channels interleaved) depends only on (seed, i): bit-identical for equal inputs, any thread
/// count (integer hashing plus one float multiply-add per element).
/// Throws std::invalid_argument for another type or sigma < 0.
cv::Mat ApplySensorNoise(const cv::Mat& radiance, double sigma, uint64_t seed);

}  // namespace mvcap
