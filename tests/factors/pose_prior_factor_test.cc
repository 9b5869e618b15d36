#include "factors/pose_prior_factor.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <random>
#include <string>

#include "factors/manifold.h"
#include "factors/noise.h"
#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::AngleDiff;
using testing::FromHomogeneous;
using testing::Homogeneous;
using testing::kNearPi;
using testing::kTestPi;

constexpr int kNumProbes = 200;

// A prior near T_w_a: small error for even samples (crossing the seam when
// T_w_a's heading is at +-(pi - 1e-3)), heading error up to pi - 0.1 for odd.
Eigen::Vector3d RandomPrior(std::mt19937& rng, const Eigen::Vector3d& T_w_a,
                            int i) {
  const double heading_error =
      (i % 2 == 0) ? testing::Gaussian(rng, 0.01)
                   : testing::Uniform(rng, -(kTestPi - 0.1), kTestPi - 0.1);
  return Eigen::Vector3d(
      T_w_a(0) + testing::Gaussian(rng, 0.5),
      T_w_a(1) + testing::Gaussian(rng, 0.5),
      std::remainder(T_w_a(2) + heading_error, 2.0 * kTestPi));
}

TEST(PosePriorFactor, ResidualMatchesHomogeneousMatrices) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumProbes; ++i) {
    const Eigen::Vector3d T_w_a = testing::RandomPose(rng, i);
    const Eigen::Vector3d T_w_prior = RandomPrior(rng, T_w_a, i);
    const auto cost =
        PosePriorFactor::Create(T_w_prior, Eigen::Matrix3d::Identity());
    const Eigen::Vector3d expected =
        FromHomogeneous(Homogeneous(T_w_prior).inverse() * Homogeneous(T_w_a));
    const Eigen::Vector3d r = testing::EvaluateResidual(*cost, {T_w_a.data()});
    EXPECT_NEAR(r(0), expected(0), 1e-9) << "sample " << i;
    EXPECT_NEAR(r(1), expected(1), 1e-9) << "sample " << i;
    EXPECT_NEAR(AngleDiff(r(2), expected(2)), 0.0, 1e-9) << "sample " << i;
    EXPECT_TRUE(testing::InHalfOpenPiRange(r(2))) << r(2);
  }
}

TEST(PosePriorFactor, HeadingErrorAcrossTheSeamIsSmall) {
  const Eigen::Vector3d T_w_a(2.0, 3.0, -kNearPi);
  const Eigen::Vector3d T_w_prior(2.0, 3.0, kNearPi);
  const auto cost =
      PosePriorFactor::Create(T_w_prior, Eigen::Matrix3d::Identity());
  const Eigen::Vector3d r = testing::EvaluateResidual(*cost, {T_w_a.data()});
  EXPECT_NEAR(r(0), 0.0, 1e-15);
  EXPECT_NEAR(r(1), 0.0, 1e-15);
  EXPECT_NEAR(r(2), 2e-3, 1e-12);
}

TEST(PosePriorFactor, WhitenedCostIsMahalanobisWithDenseInformation) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumProbes; ++i) {
    const Eigen::Vector3d T_w_a = testing::RandomPose(rng, i);
    const Eigen::Vector3d T_w_prior = RandomPrior(rng, T_w_a, i);
    const Eigen::Matrix3d omega = testing::RandomSpd<3>(rng);
    Eigen::Matrix3d u;
    ASSERT_TRUE(SqrtInformationFromInformation<3>(omega, &u).ok());
    const auto cost = PosePriorFactor::Create(T_w_prior, u);
    const Eigen::Vector3d e =
        FromHomogeneous(Homogeneous(T_w_prior).inverse() * Homogeneous(T_w_a));
    const double mahalanobis = e.dot(omega * e);
    EXPECT_NEAR(testing::EvaluateResidual(*cost, {T_w_a.data()}).squaredNorm(),
                mahalanobis, 1e-9 * (1.0 + mahalanobis))
        << "sample " << i;
  }
}

TEST(PosePriorFactor, JacobianMatchesNumericDifferentiation) {
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold se2;
  double worst = 0.0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Eigen::Vector3d T_w_a = testing::RandomPose(rng, i);
    const Eigen::Vector3d T_w_prior = RandomPrior(rng, T_w_a, i);
    Eigen::Matrix3d u;
    ASSERT_TRUE(
        SqrtInformationFromInformation<3>(testing::RandomSpd<3>(rng), &u).ok());
    const auto cost = PosePriorFactor::Create(T_w_prior, u);
    EXPECT_TRUE(
        testing::JacobiansMatchNumeric(*cost, {T_w_a.data()}, {&se2}, &worst))
        << "sample " << i << " a " << T_w_a.transpose() << " prior "
        << T_w_prior.transpose();
  }
  RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
}

}  // namespace
}  // namespace splam
