#include "factors/relative_pose_factor.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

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
using testing::Uniform;

constexpr int kNumProbes = 200;

struct Case {
  Eigen::Vector3d T_w_a;
  Eigen::Vector3d T_w_b;
  Eigen::Vector3d T_ab_measured;
};

// Sample i: T_a_b's heading is at +-(pi - 1e-3) for half of the samples
// (i % 4 < 2). Even samples measure T_a_b with small noise, so the raw
// heading difference crosses the seam whenever T_a_b is near it; odd samples
// have a large heading residual, up to pi - 0.1.
Case RandomCase(std::mt19937& rng, int i) {
  Case c;
  c.T_w_a = testing::RandomPose(rng, i + 2);
  const Eigen::Vector3d T_a_b(Uniform(rng, -5, 5), Uniform(rng, -5, 5),
                              testing::RandomAngle(rng, i));
  c.T_w_b = FromHomogeneous(Homogeneous(c.T_w_a) * Homogeneous(T_a_b));
  const double heading_error =
      (i % 2 == 0) ? testing::Gaussian(rng, 0.01)
                   : Uniform(rng, -(kTestPi - 0.1), kTestPi - 0.1);
  c.T_ab_measured =
      Eigen::Vector3d(T_a_b(0) + testing::Gaussian(rng, 0.05),
                      T_a_b(1) + testing::Gaussian(rng, 0.05),
                      std::remainder(T_a_b(2) + heading_error, 2.0 * kTestPi));
  return c;
}

// e = Log(T_meas^-1 T_w_a^-1 T_w_b), by 3x3 matrix inverses.
Eigen::Vector3d ExpectedError(const Case& c) {
  return FromHomogeneous(Homogeneous(c.T_ab_measured).inverse() *
                         Homogeneous(c.T_w_a).inverse() * Homogeneous(c.T_w_b));
}

Eigen::Vector3d Residual(const ceres::CostFunction& cost, const Case& c) {
  return testing::EvaluateResidual(cost, {c.T_w_a.data(), c.T_w_b.data()});
}

TEST(RelativePoseFactor, ResidualMatchesHomogeneousMatrices) {
  std::mt19937 rng(testing::kSeed);
  int crossed_seam = 0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = RandomCase(rng, i);
    const auto cost = RelativePoseFactor::Create(c.T_ab_measured,
                                                 Eigen::Matrix3d::Identity());
    const Eigen::Vector3d expected = ExpectedError(c);
    const Eigen::Vector3d r = Residual(*cost, c);
    EXPECT_NEAR(r(0), expected(0), 1e-9) << "sample " << i;
    EXPECT_NEAR(r(1), expected(1), 1e-9) << "sample " << i;
    EXPECT_NEAR(AngleDiff(r(2), expected(2)), 0.0, 1e-9) << "sample " << i;
    EXPECT_TRUE(testing::InHalfOpenPiRange(r(2))) << r(2);
    const double raw = c.T_w_b(2) - c.T_w_a(2) - c.T_ab_measured(2);
    if (std::abs(raw) > kTestPi && std::abs(r(2)) < 0.1) ++crossed_seam;
  }
  // The sampler must really exercise the wrap.
  EXPECT_GE(crossed_seam, 20);
}

TEST(RelativePoseFactor, SmallHeadingErrorAcrossTheSeam) {
  // Relative heading pi - 1e-3 measured as -pi + 1e-3: the error is -2e-3,
  // not 2 pi - 2e-3.
  const Eigen::Vector3d T_w_a(0.0, 0.0, 0.5);
  const Eigen::Vector3d T_w_b(0.0, 0.0, 0.5 + kNearPi);
  const Eigen::Vector3d T_ab_measured(0.0, 0.0, -kNearPi);
  const auto cost =
      RelativePoseFactor::Create(T_ab_measured, Eigen::Matrix3d::Identity());
  const Eigen::Vector3d r =
      testing::EvaluateResidual(*cost, {T_w_a.data(), T_w_b.data()});
  EXPECT_NEAR(r(2), -2e-3, 1e-12);
}

TEST(RelativePoseFactor, TranslationErrorIsInTheMeasurementFrame) {
  // T_a_b = (1, 0, pi/2), measured as (0, 0, pi/2): the translation error,
  // expressed in the measurement's frame (rotated by pi/2), is (0, -1); the
  // pose-a-frame error of Ceres' pose_graph_2d example would be (1, 0).
  const Eigen::Vector3d T_w_a(0.0, 0.0, 0.0);
  const Eigen::Vector3d T_w_b(1.0, 0.0, kPi / 2);
  const auto cost = RelativePoseFactor::Create(Eigen::Vector3d(0, 0, kPi / 2),
                                               Eigen::Matrix3d::Identity());
  const Eigen::Vector3d r =
      testing::EvaluateResidual(*cost, {T_w_a.data(), T_w_b.data()});
  EXPECT_NEAR(r(0), 0.0, 1e-15);
  EXPECT_NEAR(r(1), -1.0, 1e-15);
  EXPECT_NEAR(r(2), 0.0, 1e-15);
}

TEST(RelativePoseFactor, WhitenedCostIsMahalanobisWithDenseInformation) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = RandomCase(rng, i);
    const Eigen::Matrix3d omega = testing::RandomSpd<3>(rng);
    Eigen::Matrix3d u;
    ASSERT_TRUE(SqrtInformationFromInformation<3>(omega, &u).ok());
    const auto cost = RelativePoseFactor::Create(c.T_ab_measured, u);
    Eigen::Vector3d e = ExpectedError(c);
    const double mahalanobis = e.dot(omega * e);
    EXPECT_NEAR(Residual(*cost, c).squaredNorm(), mahalanobis,
                1e-9 * (1.0 + mahalanobis))
        << "sample " << i;
  }
}

TEST(RelativePoseFactor, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold se2;
  double worst = 0.0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = RandomCase(rng, i);
    Eigen::Matrix3d u;
    ASSERT_TRUE(
        SqrtInformationFromInformation<3>(testing::RandomSpd<3>(rng), &u).ok());
    const auto cost = RelativePoseFactor::Create(c.T_ab_measured, u);
    EXPECT_TRUE(testing::JacobiansMatchNumeric(
        *cost, {c.T_w_a.data(), c.T_w_b.data()}, {&se2, &se2}, &worst))
        << "sample " << i << " a " << c.T_w_a.transpose() << " b "
        << c.T_w_b.transpose() << " z " << c.T_ab_measured.transpose();
  }
  RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
  EXPECT_LT(worst, testing::kJacobianRelativePrecision);
}

// A cost function whose Jacobian for block 0 is off by 0.1 % in one entry:
// the gradient check must reject it, or the test above proves nothing.
class CorruptedJacobian final : public ceres::CostFunction {
 public:
  explicit CorruptedJacobian(std::unique_ptr<ceres::CostFunction> inner)
      : inner_(std::move(inner)) {
    *mutable_parameter_block_sizes() = inner_->parameter_block_sizes();
    set_num_residuals(inner_->num_residuals());
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!inner_->Evaluate(parameters, residuals, jacobians)) return false;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      jacobians[0][2] *= 1.001;  // d r_0 / d theta_a
    }
    return true;
  }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
};

TEST(RelativePoseFactor, GradientCheckHasTeeth) {
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold se2;
  for (int i = 0; i < 10; ++i) {
    const Case c = RandomCase(rng, i);
    const CorruptedJacobian corrupted(RelativePoseFactor::Create(
        c.T_ab_measured, Eigen::Matrix3d::Identity()));
    EXPECT_FALSE(testing::JacobiansMatchNumeric(
        corrupted, {c.T_w_a.data(), c.T_w_b.data()}, {&se2, &se2}))
        << "sample " << i;
  }
}

}  // namespace
}  // namespace splam
