#include "factors/manifold.h"

#include <ceres/manifold_test_utils.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <random>

#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::kNearPi;
using testing::kTestPi;
using testing::Uniform;

// The invariants are exact up to rounding: Plus/Minus are additions and one
// wrap, and the Ridders derivative of a linear map is exact to ~1e-12.
constexpr double kInvariantTolerance = 1e-9;
constexpr int kNumSamples = 200;

// EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD names ceres' matchers and
// ceres::Vector unqualified and declares a local, so it runs in its own scope.
void ExpectInvariants(const ceres::Manifold& manifold, const ceres::Vector& x,
                      const ceres::Vector& delta, const ceres::Vector& y) {
  using ceres::HasCorrectMinusJacobianAt;
  using ceres::HasCorrectPlusJacobianAt;
  using ceres::HasCorrectRightMultiplyByPlusJacobianAt;
  using ceres::MinusPlusIsIdentityAt;
  using ceres::MinusPlusJacobianIsIdentityAt;
  using ceres::PlusMinusIsIdentityAt;
  using ceres::Vector;
  using ceres::XMinusXIsZeroAt;
  using ceres::XPlusZeroIsXAt;
  EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y,
                                       kInvariantTolerance);
}

// An angle in (-pi, pi]: +-(pi - 1e-2) for a quarter of the samples each,
// uniform otherwise. Ceres' Plus/Minus Jacobian matchers use Ridders with a
// fixed 1e-4 step, whose first evaluation is 32 times that (3.2e-3) away;
// within that distance of the seam the ambient-coordinate Plus jumps by 2 pi
// by construction (the numeric "Jacobian" becomes ~-2e3), so the samples
// near the seam sit 1e-2 from it.
double SeamAngle(std::mt19937& rng, int i) {
  constexpr double kNearSeam = kTestPi - 1e-2;
  switch (i % 4) {
    case 0:
      return kNearSeam;
    case 1:
      return -kNearSeam;
    default:
      return Uniform(rng, -kTestPi, kTestPi);
  }
}

ceres::Vector RandomSe2(std::mt19937& rng, int i) {
  ceres::Vector x(3);
  x << Uniform(rng, -50, 50), Uniform(rng, -50, 50), SeamAngle(rng, i);
  return x;
}

ceres::Vector RandomLine(std::mt19937& rng, int i) {
  ceres::Vector x(2);
  x << SeamAngle(rng, i), Uniform(rng, 0, 20);
  return x;
}

TEST(Se2Manifold, InvariantsHold) {
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold manifold;
  for (int i = 0; i < kNumSamples; ++i) {
    const ceres::Vector x = RandomSe2(rng, i);
    ceres::Vector delta(3);
    delta << Uniform(rng, -2, 2), Uniform(rng, -2, 2),
        Uniform(rng, -kTestPi / 2, kTestPi / 2);
    const ceres::Vector y = RandomSe2(rng, i + 1);
    SCOPED_TRACE(::testing::Message()
                 << "sample " << i << " x " << x.transpose() << " delta "
                 << delta.transpose());
    ExpectInvariants(manifold, x, delta, y);
  }
}

TEST(LineManifold, InvariantsHold) {
  std::mt19937 rng(testing::kSeed);
  const LineManifold manifold;
  for (int i = 0; i < kNumSamples; ++i) {
    const ceres::Vector x = RandomLine(rng, i);
    ceres::Vector delta(2);
    delta << Uniform(rng, -kTestPi / 2, kTestPi / 2), Uniform(rng, -2, 2);
    const ceres::Vector y = RandomLine(rng, i + 1);
    SCOPED_TRACE(::testing::Message()
                 << "sample " << i << " x " << x.transpose() << " delta "
                 << delta.transpose());
    ExpectInvariants(manifold, x, delta, y);
  }
}

TEST(Se2Manifold, PlusWrapsOnlyTheHeading) {
  const Se2Manifold manifold;
  EXPECT_EQ(manifold.AmbientSize(), 3);
  EXPECT_EQ(manifold.TangentSize(), 3);
  const double x[3] = {4.0, -3.0, kNearPi};
  const double delta[3] = {10.0, 7.0, 0.01};
  double out[3];
  ASSERT_TRUE(manifold.Plus(x, delta, out));
  EXPECT_DOUBLE_EQ(out[0], 14.0);  // not wrapped although > pi
  EXPECT_DOUBLE_EQ(out[1], 4.0);
  EXPECT_NEAR(out[2], -kTestPi + 0.009, 1e-12);
}

TEST(Se2Manifold, MinusIsTheShortWayRound) {
  const Se2Manifold manifold;
  const double y[3] = {1.0, 2.0, -kNearPi};
  const double x[3] = {-1.0, 5.0, kNearPi};
  double y_minus_x[3];
  ASSERT_TRUE(manifold.Minus(y, x, y_minus_x));
  EXPECT_DOUBLE_EQ(y_minus_x[0], 2.0);
  EXPECT_DOUBLE_EQ(y_minus_x[1], -3.0);
  EXPECT_NEAR(y_minus_x[2], 2e-3, 1e-12);
}

TEST(LineManifold, WrapsOnlyAlpha) {
  const LineManifold manifold;
  EXPECT_EQ(manifold.AmbientSize(), 2);
  EXPECT_EQ(manifold.TangentSize(), 2);
  const double x[2] = {-kNearPi, 6.0};
  const double delta[2] = {-0.01, 5.0};
  double out[2];
  ASSERT_TRUE(manifold.Plus(x, delta, out));
  EXPECT_NEAR(out[0], kTestPi - 0.009, 1e-12);
  EXPECT_DOUBLE_EQ(out[1], 11.0);
  double back[2];
  ASSERT_TRUE(manifold.Minus(out, x, back));
  EXPECT_NEAR(back[0], -0.01, 1e-12);
  EXPECT_NEAR(back[1], 5.0, 1e-12);
}

}  // namespace
}  // namespace splam
