// Seeded random streams for the simulators. Internal: not installed.
// std::mt19937's output and std::seed_seq are fixed by the standard; the
// std:: distributions are not, so the conversions to doubles are done here
// and runs are identical across standard libraries.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "factors/angle.h"

namespace splam {
namespace internal {

class Rng {
 public:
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
  /// Standard normal (Box-Muller; one draw per call, no hidden state).
  double Gaussian() {
    const double u1 = 1.0 - Uniform01();  // (0, 1]: log is finite.
    const double u2 = Uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }

 private:
  std::mt19937 engine_;
};

}  // namespace internal
}  // namespace splam
