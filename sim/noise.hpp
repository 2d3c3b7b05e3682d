// Pixel noise reproducible across platforms (spec §11): std::mt19937_64 seeded with the
// scenario's seed, two 53-bit uniforms per normal, Box-Muller written out (the output of
// std::normal_distribution differs between standard libraries).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace uvs {

class PixelNoise {
 public:
  explicit PixelNoise(std::uint64_t seed) : rng_(seed) {}

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

  /// Standard normal: sqrt(-2 ln u1) cos(2 pi u2), u1 in (0, 1].
  double Normal() {
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 rng_;
};

}  // namespace uvs
