#include "render/procedural.h"

#include <array>
#include <cmath>
#include <memory>

namespace mvcap {
namespace {

double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }
double Lerp(double a, double b, double t) { return a + (b - a) * t; }

// Standard normal quantile: Acklam's rational approximation refined by one Halley step.
double NormalQuantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double lo = 0.02425;
  double x;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - lo) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

const std::array<float, 65536>& NormalTable() {
  static const std::unique_ptr<std::array<float, 65536>> table = [] {
    auto t = std::make_unique<std::array<float, 65536>>();
    for (int i = 0; i < 65536; ++i)
      (*t)[i] = static_cast<float>(NormalQuantile((i + 0.5) / 65536.0));
    return t;
  }();
  return *table;
}

}  // namespace

float StandardNormalFromBits(uint16_t bits) { return NormalTable()[bits]; }

uint64_t HashMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t HashCombine(uint64_t seed, int64_t a, int64_t b, int64_t c) {
  uint64_t h = HashMix64(seed);
  h = HashMix64(h ^ static_cast<uint64_t>(a));
  h = HashMix64(h ^ static_cast<uint64_t>(b));
  return HashMix64(h ^ static_cast<uint64_t>(c));
}

double HashToUnit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }

double ValueNoise2(uint64_t seed, double x, double y) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy);
  const double tx = Smooth(x - fx), ty = Smooth(y - fy);
  const double v00 = HashToUnit(HashCombine(seed, ix, iy));
  const double v10 = HashToUnit(HashCombine(seed, ix + 1, iy));
  const double v01 = HashToUnit(HashCombine(seed, ix, iy + 1));
  const double v11 = HashToUnit(HashCombine(seed, ix + 1, iy + 1));
  return Lerp(Lerp(v00, v10, tx), Lerp(v01, v11, tx), ty);
}

double ValueNoise3(uint64_t seed, double x, double y, double z) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int64_t ix = static_cast<int64_t>(fx), iy = static_cast<int64_t>(fy),
                iz = static_cast<int64_t>(fz);
  const double tx = Smooth(x - fx), ty = Smooth(y - fy), tz = Smooth(z - fz);
  double plane[2];
  for (int dz = 0; dz < 2; ++dz) {
    const double v00 = HashToUnit(HashCombine(seed, ix, iy, iz + dz));
    const double v10 = HashToUnit(HashCombine(seed, ix + 1, iy, iz + dz));
    const double v01 = HashToUnit(HashCombine(seed, ix, iy + 1, iz + dz));
    const double v11 = HashToUnit(HashCombine(seed, ix + 1, iy + 1, iz + dz));
    plane[dz] = Lerp(Lerp(v00, v10, tx), Lerp(v01, v11, tx), ty);
  }
  return Lerp(plane[0], plane[1], tz);
}

}  // namespace mvcap
