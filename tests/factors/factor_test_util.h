// Shared helpers for the factors/ tests: deterministic random poses (with a
// share of headings next to the +-pi seam), independent SE(2) reference maths
// on 3x3 homogeneous matrices, and a GradientChecker wrapper.
//
// The reference maths here deliberately does NOT call factors/ (no WrapAngle,
// no Compose/Between): expected values must be computed independently of the
// code under test (STYLE.md rule 6).
#pragma once

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace splam::testing {

/// The one seed of every randomised factors/ test (STYLE.md rule 15).
constexpr std::uint32_t kSeed = 20240917u;

constexpr double kTestPi = 3.14159265358979323846;
/// Offset from +-pi used for "near the seam" angles.
constexpr double kNearPi = kTestPi - 1e-3;

/// Relative precision for GradientChecker. Ridders' extrapolated central
/// differences reach ~1e-10 relative accuracy on these smooth residuals (the
/// worst over all probes is recorded as the worst_relative_error property
/// of each Jacobian test, see --gtest_output=xml); any modelling
/// error (a sign, a missing cos/sin factor, L instead of L^T) produces an
/// O(1e-2..1) relative error. 1e-6 sits between the two with margin both ways.
constexpr double kJacobianRelativePrecision = 1e-6;

/// Ridders' step, relative to the parameter's magnitude (absolute below 1).
/// Ceres centres its Romberg tableau on this step, so the first, largest step
/// is 2^5 = 32 times it: <= 0.064 for |x| <= 20 m and ~0.01 for an angle.
/// That stays inside the 0.1 rad kept between residual angles and the seam
/// and the 0.2 m kept from the line model's d_r = 0 flip. Ceres' default
/// (1e-2, first step 0.32 rad) would not. Input headings 1e-3 from the seam
/// may be stepped across it: every factor is 2*pi-periodic in its input
/// angles, so that is harmless.
constexpr double kRiddersInitialStep = 1e-4;

inline double Uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline double Gaussian(std::mt19937& rng, double sigma) {
  return std::normal_distribution<double>(0.0, sigma)(rng);
}

/// Angle difference reduced to [-pi, pi] with std::remainder (independent of
/// splam::WrapAngle).
inline double AngleDiff(double a, double b) {
  return std::remainder(a - b, 2.0 * kTestPi);
}

/// Angle in (-pi, pi]: sample i % 4 == 0 -> +kNearPi, == 1 -> -kNearPi,
/// otherwise uniform.
inline double RandomAngle(std::mt19937& rng, int i) {
  switch (i % 4) {
    case 0:
      return kNearPi;
    case 1:
      return -kNearPi;
    default:
      return Uniform(rng, -kTestPi, kTestPi);
  }
}

/// A pose with |x|, |y| <= 10 m and heading from RandomAngle.
inline Eigen::Vector3d RandomPose(std::mt19937& rng, int i) {
  return Eigen::Vector3d(Uniform(rng, -10, 10), Uniform(rng, -10, 10),
                         RandomAngle(rng, i));
}

/// A random SPD matrix with off-diagonal terms: A A^T + 0.5 I.
template <int N>
Eigen::Matrix<double, N, N> RandomSpd(std::mt19937& rng) {
  Eigen::Matrix<double, N, N> a;
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) a(r, c) = Uniform(rng, -1, 1);
  return a * a.transpose() + 0.5 * Eigen::Matrix<double, N, N>::Identity();
}

/// Homogeneous matrix of a pose (x, y, theta), built by hand.
inline Eigen::Matrix3d Homogeneous(const Eigen::Vector3d& pose) {
  const double c = std::cos(pose(2));
  const double s = std::sin(pose(2));
  Eigen::Matrix3d h;
  h << c, -s, pose(0), s, c, pose(1), 0, 0, 1;
  return h;
}

/// (x, y, theta) of a homogeneous matrix, theta = atan2 in [-pi, pi].
inline Eigen::Vector3d FromHomogeneous(const Eigen::Matrix3d& h) {
  return Eigen::Vector3d(h(0, 2), h(1, 2), std::atan2(h(1, 0), h(0, 0)));
}

/// Poses equal up to a 2*pi multiple in the heading.
inline ::testing::AssertionResult PosesNear(const Eigen::Vector3d& expected,
                                            const Eigen::Vector3d& actual,
                                            double tolerance) {
  const double dx = std::abs(expected(0) - actual(0));
  const double dy = std::abs(expected(1) - actual(1));
  const double dtheta = std::abs(AngleDiff(expected(2), actual(2)));
  if (dx <= tolerance && dy <= tolerance && dtheta <= tolerance) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure()
         << "expected " << expected.transpose() << ", actual "
         << actual.transpose() << " (|dx| " << dx << ", |dy| " << dy
         << ", |dtheta| " << dtheta << ", tolerance " << tolerance << ")";
}

/// True when the angle lies in (-pi, pi] (the WrapAngle contract).
inline bool InHalfOpenPiRange(double angle) {
  return angle > -kTestPi && angle <= kTestPi;
}

/// Evaluates a cost function's residuals (no Jacobians).
inline Eigen::VectorXd EvaluateResidual(const ceres::CostFunction& cost,
                                        const std::vector<const double*>& p) {
  Eigen::VectorXd r(cost.num_residuals());
  EXPECT_TRUE(cost.Evaluate(p.data(), r.data(), nullptr));
  return r;
}

/// Compares the cost function's Jacobians with Ridders numeric differentiation
/// in the manifolds' tangent spaces. `worst` (optional) accumulates the worst
/// relative error seen.
inline ::testing::AssertionResult JacobiansMatchNumeric(
    const ceres::CostFunction& cost, const std::vector<const double*>& params,
    const std::vector<const ceres::Manifold*>& manifolds,
    double* worst = nullptr) {
  ceres::NumericDiffOptions options;
  options.ridders_relative_initial_step_size = kRiddersInitialStep;
  ceres::GradientChecker checker(&cost, &manifolds, options);
  ceres::GradientChecker::ProbeResults results;
  const bool ok =
      checker.Probe(params.data(), kJacobianRelativePrecision, &results);
  if (worst != nullptr && results.maximum_relative_error > *worst) {
    *worst = results.maximum_relative_error;
  }
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << results.error_log;
}

}  // namespace splam::testing
