// A seeded random stream whose doubles are the same on every platform and
// standard library: std::mt19937's and std::seed_seq's outputs are fixed by
// the standard, the std:: distributions are not, so the conversions to
// doubles are done here. Used by every simulator and seeded experiment.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "factors/angle.h"

namespace splam {

class Rng {
 public:
  /// Independent streams of one seed: e.g. one for landmarks and one for
  /// sensor noise, so that changing one part of a set-up does not change the
  /// noise drawn elsewhere.
  Rng(uint32_t seed, uint32_t stream) {
    std::seed_seq seq{seed, stream};
    engine_.seed(seq);
  }

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform01() {
    const uint64_t high = engine_() >> 5;  // 27 bits
    const uint64_t low = engine_() >> 6;   // 26 bits
    return static_cast<double>((high << 26) | low) * 0x1.0p-53;
  }

  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }

  /// Uniform integer in [0, n) (n >= 1), without modulo bias.
  uint32_t UniformIndex(uint32_t n) {
    const uint32_t limit = UINT32_MAX - UINT32_MAX % n;
    uint32_t x;
    do {
      x = static_cast<uint32_t>(engine_());
    } while (x >= limit);
    return x % n;
  }

  /// Standard normal (Box-Muller; one draw per call, no hidden state).
  double Gaussian() {
    const double u1 = 1.0 - Uniform01();  // (0, 1]: log is finite.
    const double u2 = Uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }

 private:
  std::mt19937 engine_;
};

}  // namespace splam
