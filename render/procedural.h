#pragma once
/// Deterministic hashing and value noise for procedural textures and sensor noise. Pure integer
/// hashing (SplitMix64), so results are identical on every platform and thread count.

#include <cstdint>

namespace mvcap {

/// SplitMix64 finalizer: a bijective 64-bit mix.
uint64_t HashMix64(uint64_t x);
/// Hash of a seed and up to three integer coordinates.
uint64_t HashCombine(uint64_t seed, int64_t a, int64_t b = 0, int64_t c = 0);
/// The top 53 bits of a hash as a double in [0, 1).
double HashToUnit(uint64_t h);
/// Smooth 2D value noise in [0, 1): random values on the integer lattice, smoothstep-blended.
/// Feature size is one lattice unit (scale coordinates to choose it).
double ValueNoise2(uint64_t seed, double x, double y);
/// 3D value noise in [0, 1), as ValueNoise2.
double ValueNoise3(uint64_t seed, double x, double y, double z);
/// A standard normal sample from 16 uniform bits: the normal quantile at (bits + 0.5) / 65536
/// (a 65536-entry table, |value| <= 4.17). Fast, and exact in distribution to 1e-4 for any use
/// at 8-bit image scale.
float StandardNormalFromBits(uint16_t bits);

}  // namespace mvcap
