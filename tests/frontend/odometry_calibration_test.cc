#include "frontend/odometry_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "factors/random.h"

namespace splam {
namespace {

constexpr double kDeg = kPi / 180.0;

// Turns like a robot's between two used scans: 3-20 deg either way, and
// straight segments in between.
std::vector<double> OdometryTurns(Rng* rng, int n) {
  std::vector<double> turns;
  for (int i = 0; i < n; ++i) {
    const double u = rng->Uniform01();
    turns.push_back(i % 3 == 0 ? 0.5 * kDeg * rng->Gaussian()
                               : (u < 0.5 ? -1 : 1) *
                                     (3 + 34 * std::abs(u - 0.5)) * kDeg);
  }
  return turns;
}

// 500 seeded logs of 80 pairs, true gain 1.08, matched turns with 0.3 deg of
// noise: the estimates' mean is the prior-shrunk gain (within 3 standard
// errors) and their spread the least-squares sigma,
// sigma_m sqrt(sum o^2) / (w0 + sum o^2), within 10 % (the sample spread of
// 500 draws has a relative sigma of 1 / sqrt(2 x 500) = 3.2 %).
TEST(TurnGainEstimatorTest, RecoversAKnownGainWithItsPredictedSpread) {
  const double g = 1.08, sigma_m = 0.3 * kDeg;
  const TurnGainOptions options;
  const double w0 =
      options.prior_pairs * options.prior_turn_rad * options.prior_turn_rad;
  Rng rng(11, 3);
  double sum_error = 0, sum_error2 = 0, sum_sigma2 = 0, sum_gain = 0;
  const int trials = 500;
  for (int t = 0; t < trials; ++t) {
    TurnGainEstimator estimator;
    double oo = 0;
    int used = 0;
    for (const double o : OdometryTurns(&rng, 80)) {
      ASSERT_TRUE(estimator.Add(o, g * o + sigma_m * rng.Gaussian()).ok());
      if (std::abs(o) >= options.min_turn_rad) {
        oo += o * o;
        ++used;
      }
    }
    ASSERT_EQ(estimator.pairs_used(), used);
    ASSERT_EQ(estimator.pairs_used() + estimator.pairs_skipped(), 80);
    const double expected = (w0 + g * oo) / (w0 + oo);
    const double sigma = sigma_m * std::sqrt(oo) / (w0 + oo);
    sum_error += estimator.gain() - expected;
    sum_error2 += std::pow(estimator.gain() - expected, 2);
    sum_sigma2 += sigma * sigma;
    sum_gain += estimator.gain();
  }
  const double rms_sigma = std::sqrt(sum_sigma2 / trials);
  EXPECT_LT(std::abs(sum_error / trials), 3 * rms_sigma / std::sqrt(trials));
  const double spread = std::sqrt(sum_error2 / trials);
  EXPECT_NEAR(spread / rms_sigma, 1.0, 0.10);
  // The prior costs little of a gain 8 % off with this much turning.
  EXPECT_NEAR(sum_gain / trials, g, 0.01);
}

// One pair, exactly the formula of the header.
TEST(TurnGainEstimatorTest, OnePairIsThePriorWeightedRatio) {
  TurnGainEstimator estimator;
  ASSERT_TRUE(estimator.Add(10 * kDeg, 11 * kDeg).ok());
  const TurnGainOptions options;
  const double w0 =
      options.prior_pairs * options.prior_turn_rad * options.prior_turn_rad;
  const double o = 10 * kDeg, m = 11 * kDeg;
  EXPECT_NEAR(estimator.gain(), (w0 + o * m) / (w0 + o * o), 1e-12);
}

// A turn near pi whose match wraps to the other side counts as the turn it
// is, not as one the other way.
TEST(TurnGainEstimatorTest, AMatchAcrossPiIsTheSameTurn) {
  TurnGainEstimator wrapped, plain;
  const double o = 175 * kDeg, m = 1.05 * o;  // 183.75 deg
  ASSERT_TRUE(wrapped.Add(o, m - 2 * kPi).ok());
  ASSERT_TRUE(plain.Add(o, m).ok());
  EXPECT_NEAR(wrapped.gain(), plain.gain(), 1e-12);
  EXPECT_GT(wrapped.gain(), 1.0);
}

TEST(TurnGainEstimatorTest, StraightPairsSayNothingAndTheGainStaysOne) {
  TurnGainEstimator estimator;
  EXPECT_EQ(estimator.gain(), 1.0);
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(estimator.Add(2.0 * kDeg, 2.5 * kDeg).ok());  // below 3 deg
  }
  EXPECT_EQ(estimator.pairs_used(), 0);
  EXPECT_EQ(estimator.pairs_skipped(), 50);
  EXPECT_EQ(estimator.gain(), 1.0);
}

TEST(TurnGainEstimatorTest, TheGainIsClampedToItsBounds) {
  TurnGainEstimator up, down;
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(up.Add(10 * kDeg, 20 * kDeg).ok());
    ASSERT_TRUE(down.Add(-10 * kDeg, -2 * kDeg).ok());
  }
  const TurnGainOptions options;
  EXPECT_EQ(up.gain(), options.max_gain);
  EXPECT_EQ(down.gain(), options.min_gain);
}

TEST(TurnGainEstimatorTest, BadInputIsAnErrorAndLeavesTheEstimate) {
  TurnGainEstimator estimator;
  ASSERT_TRUE(estimator.Add(10 * kDeg, 11 * kDeg).ok());
  const double before = estimator.gain();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Status s = estimator.Add(nan, 10 * kDeg);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite turn"), std::string::npos)
      << s.message();
  EXPECT_FALSE(estimator.Add(10 * kDeg, inf).ok());
  EXPECT_EQ(estimator.gain(), before);
  EXPECT_EQ(estimator.pairs_used(), 1);

  TurnGainOptions bad;
  bad.min_gain = 1.2;  // above 1
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("min_gain"), std::string::npos) << error;
  TurnGainEstimator invalid(bad);
  s = invalid.Add(10 * kDeg, 11 * kDeg);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("turn gain:"), std::string::npos) << s.message();
  EXPECT_EQ(invalid.gain(), 1.0);
  bad = TurnGainOptions();
  bad.prior_pairs = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = TurnGainOptions();
  bad.min_turn_rad = -1;
  EXPECT_FALSE(bad.IsValid(&error));
}

}  // namespace
}  // namespace splam
