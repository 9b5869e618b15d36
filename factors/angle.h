// Angle wrapping to (-pi, pi]. Every residual and innovation that contains an
// angle goes through WrapAngle (ARCHITECTURE rule 2).
//
// The templated form works with ceres::Jet: the wrap subtracts a multiple of
// 2*pi chosen by ceil(), whose derivative is zero, so d wrap(a) / d a = 1.
#pragma once

#include <cmath>

namespace splam {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

template <typename T>
T WrapAngle(const T& angle_radians) {
  using std::ceil;
  // a - 2*pi*ceil((a - pi) / (2*pi)) lies in (-pi, pi]: a = pi maps to pi and
  // a = -pi maps to pi.
  T wrapped =
      angle_radians - T(kTwoPi) * ceil((angle_radians - T(kPi)) / T(kTwoPi));
  // Rounding of the quotient can leave a value a few ulps above pi (e.g. the
  // double just above -pi); fold it back so that (-pi, pi] holds exactly.
  if (wrapped > T(kPi)) wrapped -= T(kTwoPi);
  return wrapped;
}

/// The double overload (chosen over the template for doubles): exact for any
/// magnitude. The quotient above loses every bit of the fraction once |a| is
/// near 1e15 (WrapAngle(-1.157e17) gave -16, found by the line-extraction
/// fuzzer); std::remainder is exact. NaN and +-inf give NaN, as above.
inline double WrapAngle(double angle_radians) {
  double wrapped = std::remainder(angle_radians, kTwoPi);  // in [-pi, pi]
  if (wrapped <= -kPi) wrapped += kTwoPi;
  return wrapped;
}

}  // namespace splam
