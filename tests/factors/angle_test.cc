#include "factors/angle.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::AngleDiff;
using testing::InHalfOpenPiRange;
using testing::kTestPi;

TEST(WrapAngle, SeamMapsToPlusPi) {
  EXPECT_EQ(WrapAngle(kPi), kPi);
  EXPECT_EQ(WrapAngle(-kPi), kPi);
  EXPECT_EQ(WrapAngle(3.0 * kPi), kPi);
  EXPECT_EQ(WrapAngle(-3.0 * kPi), kPi);
  EXPECT_EQ(WrapAngle(5.0 * kPi), kPi);
}

TEST(WrapAngle, FixedPoints) {
  EXPECT_EQ(WrapAngle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(WrapAngle(1.0), 1.0);
  EXPECT_DOUBLE_EQ(WrapAngle(-1.0), -1.0);
  EXPECT_DOUBLE_EQ(WrapAngle(kPi - 1e-3), kPi - 1e-3);
  EXPECT_DOUBLE_EQ(WrapAngle(-kPi + 1e-3), -kPi + 1e-3);
}

TEST(WrapAngle, FullTurnsVanish) {
  EXPECT_NEAR(WrapAngle(2.0 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(WrapAngle(-2.0 * kPi), 0.0, 1e-15);
  EXPECT_NEAR(WrapAngle(kPi + 0.5), -kPi + 0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(-kPi - 0.5), kPi - 0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(0.25 + 20.0 * kTwoPi), 0.25, 1e-13);
}

TEST(WrapAngle, LargeValuesStayInRangeAndCongruent) {
  for (double a : {1e3, -1e3, 1e6, -1e6, 123456.789, -98765.4321}) {
    const double w = WrapAngle(a);
    EXPECT_TRUE(InHalfOpenPiRange(w)) << a << " -> " << w;
    // remainder() is exact; the only error is WrapAngle's own rounding of
    // 2*pi*n, which grows like |a| * eps.
    EXPECT_NEAR(AngleDiff(w, a), 0.0, 1e-15 * std::abs(a) + 1e-15) << a;
  }
}

// Found by the line-extraction fuzzer: the quotient form returned -16 for
// -1.157e17 (readers then handed out unwrapped angles). Every finite double
// must land in (-pi, pi] (the template's quotient form cannot: below it).
TEST(WrapAngle, HugeValuesStayInRange) {
  for (double a : {-1.157e17, 1.157e17, 1e15, -3e15, 1e100, -1e300,
                   std::numeric_limits<double>::max(),
                   -std::numeric_limits<double>::max()}) {
    const double w = WrapAngle(a);
    EXPECT_TRUE(InHalfOpenPiRange(w)) << a << " -> " << w;
  }
  EXPECT_TRUE(std::isnan(WrapAngle(std::numeric_limits<double>::infinity())));
  EXPECT_TRUE(std::isnan(WrapAngle(std::numeric_limits<double>::quiet_NaN())));
}

// The contract is the half-open (-pi, pi]. Values one or a few ulps next to
// an odd multiple of pi are where ceil() and the rounding of (a - pi) / 2pi
// disagree; e.g. nextafter(-pi, 0) used to map to pi + 1 ulp.
TEST(WrapAngle, HalfOpenRangeHoldsNextToEveryOddMultipleOfPi) {
  int checked = 0;
  for (int k = -2001; k <= 2001; k += 2) {
    for (double direction : {std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity()}) {
      double a = k * kPi;
      for (int ulp = 0; ulp < 6; ++ulp) {
        const double w = WrapAngle(a);
        ASSERT_TRUE(InHalfOpenPiRange(w)) << "WrapAngle(" << a << ") = " << w
                                          << " (" << (w - kPi) << " beyond pi)";
        a = std::nextafter(a, direction);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 10000);
}

TEST(WrapAngle, RandomValuesStayInRangeAndCongruent) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < 100000; ++i) {
    const double a = testing::Uniform(rng, -100.0, 100.0);
    const double w = WrapAngle(a);
    ASSERT_TRUE(InHalfOpenPiRange(w)) << a << " -> " << w;
    ASSERT_NEAR(AngleDiff(w, a), 0.0, 1e-13) << a;
  }
}

TEST(WrapAngle, JetDerivativeIsOne) {
  using Jet = ceres::Jet<double, 2>;
  for (double a : {0.0, 1.0, -2.5, kPi - 1e-3, -kPi + 1e-3, kPi + 1e-3,
                   -kPi - 1e-3, 3.0 * kPi + 0.1, -7.0, 1e4}) {
    Jet x(a, 0);
    x.v[1] = 0.5;  // a second, scaled direction must be carried through too.
    const Jet w = WrapAngle(x);
    EXPECT_EQ(w.v[0], 1.0) << a;
    EXPECT_EQ(w.v[1], 0.5) << a;
    // The double overload wraps by std::remainder, the template by its
    // quotient: equal up to the rounding of 2*pi*n (a few ulps of |a|).
    EXPECT_NEAR(w.a, WrapAngle(a), 4e-16 * std::max(1.0, std::abs(a))) << a;
  }
}

}  // namespace
}  // namespace splam
