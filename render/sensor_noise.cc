#include "render/sensor_noise.h"

#include <cmath>
#include <stdexcept>

#include "render/procedural.h"

namespace mvcap {

cv::Mat ApplySensorNoise(const cv::Mat& radiance, double sigma, uint64_t seed) {
  if (radiance.type() != CV_32FC1 && radiance.type() != CV_32FC3)
    throw std::invalid_argument("ApplySensorNoise: radiance must be CV_32FC1 or CV_32FC3");
  if (!(sigma >= 0) || !std::isfinite(sigma))
    throw std::invalid_argument("ApplySensorNoise: sigma must be >= 0");
  const int channels = radiance.channels();
  cv::Mat out(radiance.size(), CV_8UC(channels));
  const uint64_t stream = HashMix64(seed ^ 0x5E5502A015E00001ull);
  const int n = radiance.cols * channels;
  const uint64_t groups_per_row = static_cast<uint64_t>((n + 3) / 4);
  const float s = static_cast<float>(sigma);
  for (int r = 0; r < radiance.rows; ++r) {
    const float* in = radiance.ptr<float>(r);
    uint8_t* o = out.ptr<uint8_t>(r);
    if (sigma == 0) {
      for (int i = 0; i < n; ++i) o[i] = cv::saturate_cast<uint8_t>(in[i]);
      continue;
    }
    // One 64-bit SplitMix64 output per 4 elements, 16 bits each through the normal quantile.
    for (int i = 0; i < n; i += 4) {
      const uint64_t h = HashMix64(stream + r * groups_per_row + i / 4);
      for (int k = 0; k < 4 && i + k < n; ++k) {
        const float z = StandardNormalFromBits(static_cast<uint16_t>(h >> (16 * k)));
        o[i + k] = cv::saturate_cast<uint8_t>(in[i + k] + s * z);
      }
    }
  }
  return out;
}

}  // namespace mvcap
