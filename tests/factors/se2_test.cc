#include "factors/se2.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <random>

#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::FromHomogeneous;
using testing::Homogeneous;
using testing::InHalfOpenPiRange;
using testing::PosesNear;
using testing::RandomPose;

constexpr int kNumSamples = 200;
constexpr double kTol = 1e-12;  // a few ulps of |x| <= 30 m after 2 products.

TEST(Se2, ComposeMatchesHomogeneousProduct) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector3d b = RandomPose(rng, i + 1);
    const Eigen::Vector3d expected =
        FromHomogeneous(Homogeneous(a) * Homogeneous(b));
    const Eigen::Vector3d actual = Compose(a, b);
    EXPECT_TRUE(PosesNear(expected, actual, kTol)) << "sample " << i;
    EXPECT_TRUE(InHalfOpenPiRange(actual(2))) << actual(2);
  }
}

TEST(Se2, InverseMatchesMatrixInverse) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector3d expected =
        FromHomogeneous(Homogeneous(a).inverse().eval());
    const Eigen::Vector3d actual = Inverse(a);
    EXPECT_TRUE(PosesNear(expected, actual, kTol)) << "sample " << i;
    EXPECT_TRUE(InHalfOpenPiRange(actual(2))) << actual(2);
  }
}

TEST(Se2, InverseOfPiHeadingStaysInRange) {
  const Eigen::Vector3d a(1.0, 2.0, kPi);
  const Eigen::Vector3d inv = Inverse(a);
  EXPECT_EQ(inv(2), kPi);  // -pi wraps to +pi.
  EXPECT_NEAR(inv(0), 1.0, 1e-15);
  EXPECT_NEAR(inv(1), 2.0, 1e-15);
}

TEST(Se2, ComposeWithInverseIsIdentity) {
  std::mt19937 rng(testing::kSeed);
  const Eigen::Vector3d identity = Eigen::Vector3d::Zero();
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    EXPECT_TRUE(PosesNear(identity, Compose(Inverse(a), a), kTol)) << i;
    EXPECT_TRUE(PosesNear(identity, Compose(a, Inverse(a)), kTol)) << i;
  }
}

TEST(Se2, BetweenUndoesCompose) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector3d b = RandomPose(rng, i + 2);
    EXPECT_TRUE(PosesNear(b, Between(a, Compose(a, b)), kTol)) << i;
    EXPECT_TRUE(PosesNear(Compose(Inverse(a), b), Between(a, b), kTol)) << i;
  }
}

TEST(Se2, BetweenMatchesThesisEq542) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector3d b = RandomPose(rng, i + 3);
    const double c = std::cos(a(2));
    const double s = std::sin(a(2));
    const Eigen::Vector3d expected((b(0) - a(0)) * c + (b(1) - a(1)) * s,
                                   -(b(0) - a(0)) * s + (b(1) - a(1)) * c,
                                   b(2) - a(2));
    const Eigen::Vector3d actual = Between(a, b);
    EXPECT_TRUE(PosesNear(expected, actual, kTol)) << i;
    EXPECT_TRUE(InHalfOpenPiRange(actual(2))) << actual(2);
  }
}

TEST(Se2, ComposeIsAssociative) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector3d b = RandomPose(rng, i + 1);
    const Eigen::Vector3d c = RandomPose(rng, i + 2);
    EXPECT_TRUE(
        PosesNear(Compose(Compose(a, b), c), Compose(a, Compose(b, c)), 1e-11))
        << i;
  }
}

TEST(Se2, TransformPointMatchesHomogeneous) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumSamples; ++i) {
    const Eigen::Vector3d a = RandomPose(rng, i);
    const Eigen::Vector2d p(testing::Uniform(rng, -20, 20),
                            testing::Uniform(rng, -20, 20));
    const Eigen::Vector3d expected = Homogeneous(a) * p.homogeneous();
    const Eigen::Vector2d actual = TransformPoint(a, p);
    EXPECT_NEAR(actual(0), expected(0), kTol);
    EXPECT_NEAR(actual(1), expected(1), kTol);
    const Eigen::Vector3d expected_inverse =
        Homogeneous(a).inverse() * p.homogeneous();
    const Eigen::Vector2d actual_inverse = InverseTransformPoint(a, p);
    EXPECT_NEAR(actual_inverse(0), expected_inverse(0), kTol);
    EXPECT_NEAR(actual_inverse(1), expected_inverse(1), kTol);
    const Eigen::Vector2d round_trip =
        InverseTransformPoint(a, TransformPoint(a, p));
    EXPECT_NEAR(round_trip(0), p(0), kTol);
    EXPECT_NEAR(round_trip(1), p(1), kTol);
  }
}

TEST(Se2, KnownValues) {
  // Robot at (1, 2) facing +y; a point 1 m ahead is at (1, 3) in the world.
  const Eigen::Vector3d a(1.0, 2.0, kPi / 2);
  const Eigen::Vector2d p_w = TransformPoint(a, Eigen::Vector2d(1.0, 0.0));
  EXPECT_NEAR(p_w(0), 1.0, 1e-15);
  EXPECT_NEAR(p_w(1), 3.0, 1e-15);
  // Turning by 3/4 pi twice gives 3/2 pi, which wraps to -pi/2.
  const Eigen::Vector3d turn(0.0, 0.0, 0.75 * kPi);
  EXPECT_NEAR(Compose(turn, turn)(2), -0.5 * kPi, 1e-15);
}

TEST(Se2, WorksWithJets) {
  using Jet = ceres::Jet<double, 3>;
  const Eigen::Vector3d a(0.3, -1.0, kPi - 1e-3);
  const Vector3<Jet> a_jet(Jet(a(0), 0), Jet(a(1), 1), Jet(a(2), 2));
  const Vector3<double> b(2.0, 1.0, 0.5);
  const Vector3<Jet> composed = Compose(a_jet, Vector3<Jet>(b.cast<Jet>()));
  // d theta_c / d theta_a = 1 across the wrap; d x_c / d theta_a = -(R' b)_y.
  EXPECT_DOUBLE_EQ(composed(2).v[2], 1.0);
  const double c = std::cos(a(2));
  const double s = std::sin(a(2));
  EXPECT_NEAR(composed(0).v[2], -s * b(0) - c * b(1), 1e-15);
  EXPECT_NEAR(composed(1).v[2], c * b(0) - s * b(1), 1e-15);
  EXPECT_DOUBLE_EQ(composed(0).v[0], 1.0);
  EXPECT_DOUBLE_EQ(composed(1).v[1], 1.0);
}

}  // namespace
}  // namespace splam
