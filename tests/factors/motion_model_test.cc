#include "factors/motion_model.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "factors/noise.h"
#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::kTestPi;
using testing::Uniform;

// Eq. 5.19 integrated from the identity, written out independently of
// UnicycleStep; `dv` and `domega` perturb the controls (for finite
// differences and for Monte Carlo).
Eigen::Vector3d IntegrateByHand(const std::vector<UnicycleControl>& controls,
                                const std::vector<double>& dv,
                                const std::vector<double>& domega) {
  double x = 0.0, y = 0.0, phi = 0.0;
  for (size_t n = 0; n < controls.size(); ++n) {
    const double v = controls[n].v_mps + (dv.empty() ? 0.0 : dv[n]);
    const double w =
        controls[n].omega_radps + (domega.empty() ? 0.0 : domega[n]);
    const double dt = controls[n].dt_s;
    x += v * dt * std::cos(phi + w * dt);
    y += v * dt * std::sin(phi + w * dt);
    phi += w * dt;
  }
  return Eigen::Vector3d(x, y, phi);
}

std::vector<UnicycleControl> RandomControls(std::mt19937& rng, int steps) {
  std::vector<UnicycleControl> controls(steps);
  for (UnicycleControl& u : controls) {
    u.v_mps = Uniform(rng, -0.5, 1.5);
    u.omega_radps = Uniform(rng, -1.0, 1.0);
    u.dt_s = Uniform(rng, 0.02, 0.2);
  }
  return controls;
}

TEST(UnicycleStep, MatchesEq519) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d pose = testing::RandomPose(rng, i);
    const double v = Uniform(rng, -2, 2), w = Uniform(rng, -2, 2);
    const double dt = Uniform(rng, 0.01, 0.5);
    const Eigen::Vector3d next = UnicycleStep<double>(pose, v, w, dt);
    EXPECT_NEAR(next(0), pose(0) + v * dt * std::cos(pose(2) + w * dt), 1e-14);
    EXPECT_NEAR(next(1), pose(1) + v * dt * std::sin(pose(2) + w * dt), 1e-14);
    EXPECT_NEAR(next(2), pose(2) + w * dt, 1e-14);
  }
}

// Central differences with h = 1e-6: truncation error ~h^2 |f'''| < 1e-11
// and rounding ~eps |f| / h < 3e-9 for |f| <= 12, so 1e-7 + 1e-6 |J| bounds
// the numeric error; a wrong term (e.g. dt instead of dt^2, a sign) is off by
// far more than that.
TEST(UnicycleStep, AnalyticJacobiansMatchCentralDifferences) {
  std::mt19937 rng(testing::kSeed);
  constexpr double kH = 1e-6;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d pose = testing::RandomPose(rng, i);
    const double v = Uniform(rng, -2, 2), w = Uniform(rng, -2, 2);
    const double dt = Uniform(rng, 0.01, 0.5);
    Eigen::Matrix3d d_pose;
    Eigen::Matrix<double, 3, 2> d_control;
    const Eigen::Vector3d next =
        UnicycleStep<double>(pose, v, w, dt, &d_pose, &d_control);
    EXPECT_EQ(next, UnicycleStep<double>(pose, v, w, dt));

    Eigen::Matrix3d numeric_pose;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d plus = pose, minus = pose;
      plus(k) += kH;
      minus(k) -= kH;
      numeric_pose.col(k) = (UnicycleStep<double>(plus, v, w, dt) -
                             UnicycleStep<double>(minus, v, w, dt)) /
                            (2 * kH);
    }
    Eigen::Matrix<double, 3, 2> numeric_control;
    numeric_control.col(0) = (UnicycleStep<double>(pose, v + kH, w, dt) -
                              UnicycleStep<double>(pose, v - kH, w, dt)) /
                             (2 * kH);
    numeric_control.col(1) = (UnicycleStep<double>(pose, v, w + kH, dt) -
                              UnicycleStep<double>(pose, v, w - kH, dt)) /
                             (2 * kH);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(d_pose(r, c), numeric_pose(r, c),
                    1e-7 + 1e-6 * std::abs(numeric_pose(r, c)))
            << "sample " << i << " d next(" << r << ") / d pose(" << c << ")";
      }
      for (int c = 0; c < 2; ++c) {
        EXPECT_NEAR(d_control(r, c), numeric_control(r, c),
                    1e-7 + 1e-6 * std::abs(numeric_control(r, c)))
            << "sample " << i << " d next(" << r << ") / d u(" << c << ")";
      }
    }
  }
}

TEST(IntegrateOdometry, ZeroControlsGiveZeroPoseAndCovariance) {
  // Default noise: no control noise, stabilising q = 1e-6 (only while moving).
  const std::vector<UnicycleControl> controls(10,
                                              UnicycleControl{0.0, 0.0, 0.1});
  const RelativePoseWithCovariance out =
      IntegrateOdometry(controls, UnicycleNoise{});
  EXPECT_EQ(out.T_a_b, Eigen::Vector3d::Zero());
  EXPECT_EQ(out.covariance, Eigen::Matrix3d::Zero());
  const RelativePoseWithCovariance none =
      IntegrateOdometry({}, UnicycleNoise{});
  EXPECT_EQ(none.T_a_b, Eigen::Vector3d::Zero());
  EXPECT_EQ(none.covariance, Eigen::Matrix3d::Zero());
}

// Eq. 5.40 taken literally: only Q is gated on motion, Upsilon P_w Upsilon^T
// is added at every step, so a stationary robot with noisy controls still
// gains dt^2 sigma_v^2 in x and dt^2 sigma_omega^2 in heading per step.
// (Pinned so that a change of this policy is a deliberate one.)
TEST(IntegrateOdometry, StationaryRobotStillGetsControlNoise) {
  const std::vector<UnicycleControl> controls(10,
                                              UnicycleControl{0.0, 0.0, 0.1});
  UnicycleNoise noise;
  noise.sigma_v_mps = 0.1;
  noise.sigma_omega_radps = 0.2;
  const RelativePoseWithCovariance out = IntegrateOdometry(controls, noise);
  EXPECT_EQ(out.T_a_b, Eigen::Vector3d::Zero());
  Eigen::Matrix3d expected = Eigen::Matrix3d::Zero();
  expected(0, 0) = 10 * 0.01 * 0.01;
  expected(2, 2) = 10 * 0.01 * 0.04;
  EXPECT_TRUE(out.covariance.isApprox(expected, 1e-12)) << out.covariance;
}

TEST(IntegrateOdometry, StraightLine) {
  const std::vector<UnicycleControl> controls(10,
                                              UnicycleControl{1.0, 0.0, 0.1});
  UnicycleNoise noise;
  noise.sigma_v_mps = 0.05;
  noise.sigma_omega_radps = 0.01;
  const RelativePoseWithCovariance out = IntegrateOdometry(controls, noise);
  EXPECT_NEAR(out.T_a_b(0), 1.0, 1e-12);
  EXPECT_EQ(out.T_a_b(1), 0.0);
  EXPECT_EQ(out.T_a_b(2), 0.0);
  // Along the x axis the speed noise alone drives x: 10 dt^2 sigma_v^2 + Q.
  EXPECT_NEAR(out.covariance(0, 0), 10 * 0.01 * 0.05 * 0.05 + 10 * 1e-6 * 0.1,
              1e-15);
  EXPECT_EQ(out.covariance(0, 1), 0.0);
  EXPECT_EQ(out.covariance(0, 2), 0.0);
}

TEST(IntegrateOdometry, MatchesHandIntegrationAndWrapsTheHeading) {
  // 40 steps of 0.1 rad turn 4 rad in total, which wraps to 4 - 2 pi.
  const std::vector<UnicycleControl> controls(40,
                                              UnicycleControl{0.5, 1.0, 0.1});
  const RelativePoseWithCovariance out =
      IntegrateOdometry(controls, UnicycleNoise{});
  const Eigen::Vector3d expected = IntegrateByHand(controls, {}, {});
  EXPECT_NEAR(out.T_a_b(0), expected(0), 1e-12);
  EXPECT_NEAR(out.T_a_b(1), expected(1), 1e-12);
  EXPECT_NEAR(out.T_a_b(2), 4.0 - 2.0 * kTestPi, 1e-12);
  EXPECT_TRUE(testing::InHalfOpenPiRange(out.T_a_b(2)));

  std::mt19937 rng(testing::kSeed);
  for (int trial = 0; trial < 50; ++trial) {
    const std::vector<UnicycleControl> random = RandomControls(rng, 30);
    const Eigen::Vector3d by_hand = IntegrateByHand(random, {}, {});
    const RelativePoseWithCovariance integrated =
        IntegrateOdometry(random, UnicycleNoise{});
    EXPECT_TRUE(testing::PosesNear(by_hand, integrated.T_a_b, 1e-12)) << trial;
  }
}

TEST(IntegrateOdometry, CovarianceIsSymmetricPositiveDefinite) {
  std::mt19937 rng(testing::kSeed);
  UnicycleNoise noise;
  noise.sigma_v_mps = 0.05;
  noise.sigma_omega_radps = 0.02;
  for (int trial = 0; trial < 100; ++trial) {
    const RelativePoseWithCovariance out =
        IntegrateOdometry(RandomControls(rng, 1 + trial % 40), noise);
    EXPECT_EQ(out.covariance, out.covariance.transpose()) << trial;
    const Status spd = ValidateSpd<3>(out.covariance, "covariance");
    EXPECT_TRUE(spd.ok()) << trial << ": " << spd.message();
  }
}

// Eq. 5.40 is first-order propagation, so with Q = 0 it must equal
// sum_n J_n P_w J_n^T with J_n = d x_N / d u_n taken by central differences
// of the hand integration (an independent linearisation).
TEST(IntegrateOdometry, CovarianceIsTheLinearisedControlNoise) {
  std::mt19937 rng(testing::kSeed);
  UnicycleNoise noise;
  noise.sigma_v_mps = 0.07;
  noise.sigma_omega_radps = 0.03;
  noise.stabilising_noise_per_s = 0.0;
  constexpr double kH = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<UnicycleControl> controls = RandomControls(rng, 25);
    const int steps = static_cast<int>(controls.size());
    Eigen::Matrix3d expected = Eigen::Matrix3d::Zero();
    const Eigen::Matrix2d p_w =
        Eigen::Vector2d(0.07 * 0.07, 0.03 * 0.03).asDiagonal().toDenseMatrix();
    for (int n = 0; n < steps; ++n) {
      Eigen::Matrix<double, 3, 2> j_n;
      for (int c = 0; c < 2; ++c) {
        std::vector<double> plus(steps, 0.0), minus(steps, 0.0);
        plus[n] = kH;
        minus[n] = -kH;
        const Eigen::Vector3d f_plus =
            c == 0 ? IntegrateByHand(controls, plus, {})
                   : IntegrateByHand(controls, {}, plus);
        const Eigen::Vector3d f_minus =
            c == 0 ? IntegrateByHand(controls, minus, {})
                   : IntegrateByHand(controls, {}, minus);
        j_n.col(c) = (f_plus - f_minus) / (2 * kH);
      }
      expected += j_n * p_w * j_n.transpose();
    }
    const Eigen::Matrix3d actual =
        IntegrateOdometry(controls, noise).covariance;
    EXPECT_TRUE(actual.isApprox(expected, 1e-6))
        << "trial " << trial << "\nactual\n"
        << actual << "\nexpected\n"
        << expected;
  }
}

TEST(IntegrateOdometry, StabilisingNoiseIsQDtPerMovingStep) {
  UnicycleNoise noise;  // P_w = 0
  noise.stabilising_noise_per_s = 3e-6;
  // Pure rotation: Gamma = I, so Lambda = sum of Q = q dt N I exactly.
  const std::vector<UnicycleControl> turning(25,
                                             UnicycleControl{0.0, 0.5, 0.2});
  const Eigen::Matrix3d lambda = IntegrateOdometry(turning, noise).covariance;
  EXPECT_TRUE(
      lambda.isApprox(3e-6 * 0.2 * 25 * Eigen::Matrix3d::Identity(), 1e-12))
      << lambda;
  // Any motion: the heading row of Gamma is (0, 0, 1), so the heading
  // variance is q sum(dt) over the moving steps; stationary steps add nothing.
  std::mt19937 rng(testing::kSeed);
  std::vector<UnicycleControl> controls = RandomControls(rng, 30);
  double moving_time = 0.0, total_time = 0.0;
  for (size_t n = 0; n < controls.size(); ++n) {
    if (n % 3 == 0) controls[n].v_mps = controls[n].omega_radps = 0.0;
    if (controls[n].IsMoving()) moving_time += controls[n].dt_s;
    total_time += controls[n].dt_s;
  }
  ASSERT_LT(moving_time, 0.75 * total_time);  // stationary steps do exist
  const Eigen::Matrix3d mixed = IntegrateOdometry(controls, noise).covariance;
  EXPECT_NEAR(mixed(2, 2), 3e-6 * moving_time, 1e-18);
  EXPECT_GT(std::abs(mixed(2, 2) - 3e-6 * total_time), 1e-7);
}

// Monte Carlo: 20000 runs of the same controls with N(0, P_w) noise drawn on
// every step's (v, omega); the endpoint's sample covariance S must match
// Lambda. For Gaussian samples an entry S_ij has standard error
// sqrt((L_ii L_jj + L_ij^2) / (N - 1)) (~1 % of the diagonal for N = 20000);
// we allow 5 of those (false-alarm odds ~6e-7 per entry, and the seed is
// fixed). The linearisation error of eq. 5.40 is second order in the heading
// spread (~0.05 rad here), ~0.3 % of an entry, well inside one standard error.
TEST(IntegrateOdometry, MonteCarloCovarianceMatchesLambda) {
  const std::vector<UnicycleControl> controls(20,
                                              UnicycleControl{0.5, 0.4, 0.1});
  UnicycleNoise noise;
  noise.sigma_v_mps = 0.1;
  noise.sigma_omega_radps = 0.1;
  noise.stabilising_noise_per_s = 0.0;  // Q models unmodelled noise: not drawn
  const Eigen::Matrix3d lambda = IntegrateOdometry(controls, noise).covariance;

  constexpr int kSamples = 20000;
  std::mt19937 rng(testing::kSeed);
  std::vector<Eigen::Vector3d> ends;
  ends.reserve(kSamples);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<double> dv(controls.size()), domega(controls.size());
  for (int s = 0; s < kSamples; ++s) {
    for (size_t n = 0; n < controls.size(); ++n) {
      dv[n] = testing::Gaussian(rng, noise.sigma_v_mps);
      domega[n] = testing::Gaussian(rng, noise.sigma_omega_radps);
    }
    ends.push_back(IntegrateByHand(controls, dv, domega));
    mean += ends.back();
  }
  mean /= kSamples;
  Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& e : ends) {
    sample += (e - mean) * (e - mean).transpose();
  }
  sample /= (kSamples - 1);

  bool scaled_lambda_rejected = false;
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      const double standard_error = std::sqrt(
          (lambda(i, i) * lambda(j, j) + lambda(i, j) * lambda(i, j)) /
          (kSamples - 1));
      EXPECT_NEAR(sample(i, j), lambda(i, j), 5.0 * standard_error)
          << "entry (" << i << ", " << j << ")\nsample\n"
          << sample << "\nLambda\n"
          << lambda;
      if (std::abs(sample(i, j) - 1.1 * lambda(i, j)) > 5.0 * standard_error) {
        scaled_lambda_rejected = true;
      }
    }
  }
  // Teeth: a Lambda 10 % off would fail this tolerance.
  EXPECT_TRUE(scaled_lambda_rejected);
}

}  // namespace
}  // namespace splam
