#include "frontend/scan_matcher.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "datasets/internal/rng.h"
#include "datasets/laser_simulator.h"
#include "datasets/world.h"
#include "factors/chi_square.h"
#include "factors/se2.h"

namespace splam {
namespace {

World Office() {
  World w;
  const Status s = BuiltinWorld("office", &w);
  EXPECT_TRUE(s.ok()) << s.message();
  return w;
}

World Parse(const std::string& text) {
  World w;
  const Status s = ParseWorld(text, "test", &w);
  EXPECT_TRUE(s.ok()) << s.message();
  return w;
}

Eigen::Vector3d Error(const Eigen::Vector3d& estimate,
                      const Eigen::Vector3d& truth) {
  Eigen::Vector3d e = estimate - truth;
  e(2) = WrapAngle(e(2));
  return e;
}

// Two poses in the office corridor/room area as the simulator drives them:
// scans k and k + 1 of a simulated run (seed 1), so the geometry is the one
// `splam lines` sees.
struct Pair {
  Eigen::Vector3d T_w_a, T_w_b;
};

std::vector<Pair> OfficePairs() {
  const World w = Office();
  LaserWorldRun run;
  EXPECT_TRUE(SimulateLaserWorld(w, LaserWorldOptions(), 1, &run).ok());
  std::vector<Pair> pairs;
  for (size_t k = 5; k + 1 < run.true_poses.size(); k += 11) {
    pairs.push_back({run.true_poses[k], run.true_poses[k + 1]});
  }
  return pairs;
}

TEST(ScanMatcherTest, ResidualJacobianMatchesNumericDifferentiation) {
  internal::Rng rng(7, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const double phi = kPi * (2 * rng.Uniform01() - 1);
    const Eigen::Vector2d n(std::cos(phi), std::sin(phi));
    const Eigen::Vector2d c(3 * rng.Gaussian(), 3 * rng.Gaussian());
    const Eigen::Vector2d p(3 * rng.Gaussian(), 3 * rng.Gaussian());
    // Include headings next to +-pi.
    const Eigen::Vector3d T(rng.Gaussian(), rng.Gaussian(),
                            trial % 5 == 0 ? kPi - 1e-7 : 3 * rng.Gaussian());
    Eigen::Vector3d J;
    PointToLineResidual(n, c, p, T, &J);
    for (int i = 0; i < 3; ++i) {
      const double h = 1e-6;
      Eigen::Vector3d tp = T, tm = T;
      tp(i) += h;
      tm(i) -= h;
      const double numeric = (PointToLineResidual(n, c, p, tp, nullptr) -
                              PointToLineResidual(n, c, p, tm, nullptr)) /
                             (2 * h);
      EXPECT_NEAR(J(i), numeric, 1e-7) << "trial " << trial << " i " << i;
    }
  }
}

TEST(ScanMatcherTest, RecoversKnownMotionInOfficeWithinThreeSigma) {
  const World w = Office();
  const LaserOptions laser;
  internal::Rng rng(11, 2);
  auto g = [&rng]() { return rng.Gaussian(); };
  // chi2(0.9973, 3): the 3-sigma region in 3 dof.
  const double three_sigma = ChiSquareQuantile(0.9973, 3.0);
  int inside = 0, total = 0, degenerate = 0;
  for (const Pair& pair : OfficePairs()) {
    const Eigen::Vector3d truth = Between<double>(pair.T_w_a, pair.T_w_b);
    const LaserScan a = SimulateScan(w, pair.T_w_a, laser, &g, nullptr);
    const LaserScan b = SimulateScan(w, pair.T_w_b, laser, &g, nullptr);
    // A guess as noisy as the real-log odometry: 2 cm, 1 deg.
    const Eigen::Vector3d guess =
        truth + Eigen::Vector3d(0.02 * g(), 0.02 * g(), 0.017 * g());
    ScanMatchResult m;
    ASSERT_TRUE(MatchScans(a, b, guess, ScanMatcherOptions(), &m).ok());
    // Some office views are corridors: a fallback, not a wrong answer.
    if (m.outcome == ScanMatchOutcome::kDegenerate) {
      ++degenerate;
      continue;
    }
    ASSERT_TRUE(m.ok()) << ToString(m.outcome) << " at "
                        << pair.T_w_a.transpose();
    const Eigen::Vector3d e = Error(m.T_a_b, truth);
    const double nees = e.dot(m.covariance.inverse() * e);
    ++total;
    inside += nees < three_sigma;
    // Millimetre-level on a simulated office.
    EXPECT_LT(e.head<2>().norm(), 0.02)
        << "pair at " << pair.T_w_a.transpose() << " it " << m.iterations
        << " corr " << m.correspondences << "/" << m.usable_points_b << " nees "
        << nees << "\n"
        << m.covariance;
    EXPECT_LT(std::abs(e(2)), 0.005);
  }
  ASSERT_GE(total, 4) << degenerate << " degenerate";
  // At most one pair outside 3 sigma (0.27 % each by chance).
  EXPECT_GE(inside, total - 1);
}

TEST(ScanMatcherTest, CovarianceIsCalibratedByMonteCarlo) {
  // 300 noisy scan pairs at each of two office pose pairs; the reported
  // covariance against the spread of the estimates. Tolerance: with N = 300
  // the sample variance of one coordinate has a relative sigma of
  // sqrt(2 / N) = 8 %, so 3 sigma is 25 %; the covariance itself is a first
  // order approximation with correspondences that change between draws, so
  // the check is the ANEES in its 99 % chi-square band over 3N dof and each
  // variance within 30 % of the mean reported one (measured: 0.80-1.01).
  const World w = Office();
  const LaserOptions laser;
  const std::vector<Pair> pairs = OfficePairs();
  // The two best-constrained pairs (noise-free match): near the degeneracy
  // threshold some draws would fall back and bias the sample.
  std::vector<std::pair<double, int>> by_eigenvalue;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const LaserScan a =
        SimulateScan<double()>(w, pairs[k].T_w_a, laser, nullptr, nullptr);
    const LaserScan b =
        SimulateScan<double()>(w, pairs[k].T_w_b, laser, nullptr, nullptr);
    ScanMatchResult m;
    ASSERT_TRUE(MatchScans(a, b,
                           Between<double>(pairs[k].T_w_a, pairs[k].T_w_b),
                           ScanMatcherOptions(), &m)
                    .ok());
    by_eigenvalue.push_back(
        {-m.min_normalized_eigenvalue, static_cast<int>(k)});
  }
  std::sort(by_eigenvalue.begin(), by_eigenvalue.end());
  ASSERT_GE(by_eigenvalue.size(), 2u);
  const int N = 300;
  for (int which : {by_eigenvalue[0].second, by_eigenvalue[1].second}) {
    const Pair& pair = pairs[which];
    const Eigen::Vector3d truth = Between<double>(pair.T_w_a, pair.T_w_b);
    internal::Rng rng(100 + which, 3);
    auto g = [&rng]() { return rng.Gaussian(); };
    Eigen::Matrix3d sample = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d reported = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d hessian_only = Eigen::Matrix3d::Zero();
    double nees_sum = 0, nees_hessian_sum = 0;
    for (int t = 0; t < N; ++t) {
      const LaserScan a = SimulateScan(w, pair.T_w_a, laser, &g, nullptr);
      const LaserScan b = SimulateScan(w, pair.T_w_b, laser, &g, nullptr);
      const Eigen::Vector3d guess =
          truth + Eigen::Vector3d(0.02 * g(), 0.02 * g(), 0.017 * g());
      ScanMatchResult m;
      ASSERT_TRUE(MatchScans(a, b, guess, ScanMatcherOptions(), &m).ok());
      ASSERT_TRUE(m.ok()) << ToString(m.outcome) << " it " << m.iterations
                          << " corr " << m.correspondences << "/"
                          << m.usable_points_b << " trial " << t;
      const Eigen::Vector3d e = Error(m.T_a_b, truth);
      sample += e * e.transpose() / N;
      reported += m.covariance / N;
      hessian_only += m.hessian_covariance / N;
      nees_sum += e.dot(m.covariance.inverse() * e);
      nees_hessian_sum += e.dot(m.hessian_covariance.inverse() * e);
    }
    const double anees = nees_sum / N;
    const double low = ChiSquareQuantile(0.005, 3.0 * N) / N;
    const double high = ChiSquareQuantile(0.995, 3.0 * N) / N;
    EXPECT_GT(anees, low) << "pair " << which;
    EXPECT_LT(anees, high) << "pair " << which;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(sample(i, i) / reported(i, i), 1.0, 0.3)
          << "pair " << which << " coordinate " << i << "\nsample\n"
          << sample << "\nreported\n"
          << reported;
    }
    // sigma^2 H^-1 alone is overconfident: its ANEES is above the band.
    EXPECT_GT(nees_hessian_sum / N, high) << "pair " << which;
    RecordProperty("anees_pair" + std::to_string(which), std::to_string(anees));
    RecordProperty("variance_ratios_pair" + std::to_string(which),
                   std::to_string(sample(0, 0) / reported(0, 0)) + " " +
                       std::to_string(sample(1, 1) / reported(1, 1)) + " " +
                       std::to_string(sample(2, 2) / reported(2, 2)));
    RecordProperty("sigmas_pair" + std::to_string(which),
                   std::to_string(std::sqrt(reported(0, 0))) + " " +
                       std::to_string(std::sqrt(reported(1, 1))) + " " +
                       std::to_string(std::sqrt(reported(2, 2))));
    RecordProperty("anees_hessian_pair" + std::to_string(which),
                   std::to_string(nees_hessian_sum / N));
  }
}

TEST(ScanMatcherTest, FarOffGuessFallsBackToOdometry) {
  const World w = Office();
  const std::vector<Pair> pairs = OfficePairs();
  const LaserOptions laser;
  internal::Rng rng(5, 4);
  auto g = [&rng]() { return rng.Gaussian(); };
  const Pair& pair = pairs[1];
  const Eigen::Vector3d truth = Between<double>(pair.T_w_a, pair.T_w_b);
  const LaserScan a = SimulateScan(w, pair.T_w_a, laser, &g, nullptr);
  const LaserScan b = SimulateScan(w, pair.T_w_b, laser, &g, nullptr);
  // 2 m and 100 deg off: the 0.5 m gate cannot pull it in.
  const Eigen::Vector3d guess = truth + Eigen::Vector3d(2.0, -1.5, 1.75);
  ScanMatchResult m;
  ASSERT_TRUE(MatchScans(a, b, guess, ScanMatcherOptions(), &m).ok());
  EXPECT_FALSE(m.ok()) << "matched at " << m.T_a_b.transpose() << ", truth "
                       << truth.transpose();
  RelativePoseWithCovariance odo, out;
  odo.T_a_b = guess;
  odo.covariance = Eigen::Vector3d(0.01, 0.01, 0.001).asDiagonal();
  OdometrySource source;
  ASSERT_TRUE(ScanMatchedOdometry(odo, m, 0.999, &out, &source).ok());
  EXPECT_EQ(source, OdometrySource::kMatchFailed);
  EXPECT_EQ(out.T_a_b, odo.T_a_b);
}

TEST(ScanMatcherTest, MatchThatDisagreesWithOdometryIsNotUsed) {
  ScanMatchResult m;
  m.outcome = ScanMatchOutcome::kMatched;
  m.T_a_b = Eigen::Vector3d(0.5, 0.0, 0.0);
  m.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-5).asDiagonal();
  RelativePoseWithCovariance odo, out;
  odo.T_a_b = Eigen::Vector3d(0.2, 0.0, 0.0);  // 0.3 m off, sigma 1 cm
  odo.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal();
  OdometrySource source;
  ASSERT_TRUE(ScanMatchedOdometry(odo, m, 0.999, &out, &source).ok());
  EXPECT_EQ(source, OdometrySource::kMatchDisagrees);
  EXPECT_EQ(out.T_a_b, odo.T_a_b);
  // 1 sigma apart: fused.
  m.T_a_b = Eigen::Vector3d(0.21, 0.0, 0.0);
  ASSERT_TRUE(ScanMatchedOdometry(odo, m, 0.999, &out, &source).ok());
  EXPECT_EQ(source, OdometrySource::kFused);
  EXPECT_NEAR(out.T_a_b(0), 0.205, 1e-12);
}

// Two parallel 200 m walls 2 m apart: nothing constrains motion along x.
// With `cross_wall`, a wall across them 4 m ahead constrains it.
World Corridor(bool cross_wall) {
  return Parse(std::string("bounds -100 -5 100 5\nstart 0 0 0\n") +
               "wall -100 -1 100 -1\nwall -100 1 100 1\n" +
               (cross_wall ? "wall 4 -1 4 1\n" : ""));
}

TEST(ScanMatcherTest, CorridorIsDegenerate) {
  const World w = Corridor(false);
  const LaserOptions laser;
  internal::Rng rng(9, 5);
  auto g = [&rng]() { return rng.Gaussian(); };
  const Eigen::Vector3d T_w_a(0, 0, 0), T_w_b(0.3, 0.02, 0.01);
  const LaserScan a = SimulateScan(w, T_w_a, laser, &g, nullptr);
  const LaserScan b = SimulateScan(w, T_w_b, laser, &g, nullptr);
  ScanMatchResult m;
  ASSERT_TRUE(
      MatchScans(a, b,
                 Between<double>(T_w_a, T_w_b) + Eigen::Vector3d(0.05, 0, 0),
                 ScanMatcherOptions(), &m)
          .ok());
  EXPECT_EQ(m.outcome, ScanMatchOutcome::kDegenerate)
      << ToString(m.outcome) << " eigenvalue " << m.min_normalized_eigenvalue;
  // The same with a cross wall 4 m ahead is well constrained.
  const World w2 = Corridor(true);
  const LaserScan a2 = SimulateScan(w2, T_w_a, laser, &g, nullptr);
  const LaserScan b2 = SimulateScan(w2, T_w_b, laser, &g, nullptr);
  ASSERT_TRUE(
      MatchScans(a2, b2,
                 Between<double>(T_w_a, T_w_b) + Eigen::Vector3d(0.05, 0, 0),
                 ScanMatcherOptions(), &m)
          .ok());
  EXPECT_TRUE(m.ok()) << ToString(m.outcome) << " eigenvalue "
                      << m.min_normalized_eigenvalue;
  EXPECT_LT(Error(m.T_a_b, Between<double>(T_w_a, T_w_b)).head<2>().norm(),
            0.02);
}

TEST(ScanMatcherTest, CorridorSlidesWhenAllowed) {
  // The corridor of CorridorIsDegenerate, with degenerate_slide_sigma_m: the
  // match is kept across the corridor and in heading, its translation along
  // the corridor is the guess's, and its covariance there is the slide's.
  const World w = Corridor(false);
  const LaserOptions laser;
  internal::Rng rng(9, 5);
  auto g = [&rng]() { return rng.Gaussian(); };
  const Eigen::Vector3d T_w_a(0, 0, 0), T_w_b(0.3, 0.05, 0.02);
  const Eigen::Vector3d truth = Between<double>(T_w_a, T_w_b);
  // The guess is 10 cm off along, 4 cm across and 1 deg in heading.
  const Eigen::Vector3d guess = truth + Eigen::Vector3d(0.1, -0.04, 0.0175);
  ScanMatcherOptions o;
  o.degenerate_slide_sigma_m = 1.0;
  ScanMatcherOptions o2 = o;
  o2.degenerate_slide_sigma_m = 2.0;
  for (int trial = 0; trial < 20; ++trial) {
    const LaserScan a = SimulateScan(w, T_w_a, laser, &g, nullptr);
    const LaserScan b = SimulateScan(w, T_w_b, laser, &g, nullptr);
    ScanMatchResult m;
    ASSERT_TRUE(MatchScans(a, b, guess, o, &m).ok());
    ASSERT_TRUE(m.ok()) << ToString(m.outcome) << " eigenvalue "
                        << m.min_normalized_eigenvalue;
    ASSERT_TRUE(m.slid);
    // The weak direction is the corridor's axis.
    EXPECT_GT(std::abs(m.slide_direction.x()), 0.999) << m.slide_direction;
    const Eigen::Vector2d u = m.slide_direction;
    // Back at the guess along the corridor (to 1 mm: the weak direction
    // also holds a trace of heading, and the guess is 1 deg off ICP's).
    EXPECT_NEAR(u.dot(m.T_a_b.head<2>()), u.dot(guess.head<2>()), 1e-3);
    // The slide adds exactly sigma^2 along the corridor: 4 - 1 between
    // sigma 2 and sigma 1 on the same scans.
    ScanMatchResult m2;
    ASSERT_TRUE(MatchScans(a, b, guess, o2, &m2).ok());
    ASSERT_TRUE(m2.slid);
    EXPECT_NEAR(u.dot(m2.covariance.topLeftCorner<2, 2>() * u) -
                    u.dot(m.covariance.topLeftCorner<2, 2>() * u),
                3.0, 1e-9);
    // Across and in heading: the truth within 4 sigma of the covariance.
    const Eigen::Vector2d n(-u.y(), u.x());
    const Eigen::Vector3d e = Error(m.T_a_b, truth);
    const double across_sigma =
        std::sqrt(n.dot(m.covariance.topLeftCorner<2, 2>() * n));
    EXPECT_LT(std::abs(n.dot(e.head<2>())), 4.0 * across_sigma + 1e-3)
        << "trial " << trial;
    EXPECT_LT(std::abs(e(2)), 4.0 * std::sqrt(m.covariance(2, 2)))
        << "trial " << trial;
    // The guess was 4 cm and 1 deg off; the match is much nearer.
    EXPECT_LT(std::abs(n.dot(e.head<2>())), 0.01) << "trial " << trial;
    EXPECT_LT(std::abs(e(2)), 0.003) << "trial " << trial;
    // Fused with an odometry of 5 cm sigma, the result keeps the odometry
    // along the corridor (the match was put back to it there) and takes the
    // match across.
    RelativePoseWithCovariance odo, out;
    odo.T_a_b = guess;
    odo.covariance =
        Eigen::Vector3d(0.05 * 0.05, 0.05 * 0.05, 0.03 * 0.03).asDiagonal();
    OdometrySource source;
    ASSERT_TRUE(ScanMatchedOdometry(odo, m, 0.999, &out, &source).ok());
    EXPECT_EQ(source, OdometrySource::kFused);
    EXPECT_NEAR(out.T_a_b(0), guess(0), 0.01);
    EXPECT_LT(std::abs(Error(out.T_a_b, truth)(1)), 0.01);
  }
  // Where the geometry is not degenerate nothing slides.
  const World w2 = Corridor(true);
  ScanMatchResult m2;
  ASSERT_TRUE(MatchScans(SimulateScan(w2, T_w_a, laser, &g, nullptr),
                         SimulateScan(w2, T_w_b, laser, &g, nullptr), guess, o,
                         &m2)
                  .ok());
  EXPECT_TRUE(m2.ok());
  EXPECT_FALSE(m2.slid);
  EXPECT_LT(Error(m2.T_a_b, truth).head<2>().norm(), 0.02);
  // A round room seen from its centre is degenerate in heading, not along a
  // corridor: it never slides.
  std::ostringstream round;
  round << "bounds -5 -5 5 5\nstart 0 0 0\n";
  for (int i = 0; i < 72; ++i) {
    const double a0 = i * kPi / 36, a1 = (i + 1) * kPi / 36;
    round << "wall " << 3 * std::cos(a0) << " " << 3 * std::sin(a0) << " "
          << 3 * std::cos(a1) << " " << 3 * std::sin(a1) << "\n";
  }
  const World w3 = Parse(round.str());
  ScanMatchResult m3;
  ASSERT_TRUE(MatchScans(SimulateScan(w3, T_w_a, laser, &g, nullptr),
                         SimulateScan(w3, Eigen::Vector3d(0, 0, 0.02), laser,
                                      &g, nullptr),
                         Eigen::Vector3d(0, 0, 0.03), o, &m3)
                  .ok());
  EXPECT_EQ(m3.outcome, ScanMatchOutcome::kDegenerate)
      << ToString(m3.outcome) << " eigenvalue " << m3.min_normalized_eigenvalue;
  EXPECT_FALSE(m3.slid);
  // A slide sigma must be finite and >= 0.
  ScanMatcherOptions bad = o;
  bad.degenerate_slide_sigma_m = -1.0;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("degenerate_slide_sigma_m"), std::string::npos) << error;
  bad.degenerate_slide_sigma_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.IsValid(&error));
}

TEST(ScanMatcherTest, TooFewReturnsIsAFallbackNotAnError) {
  LaserScan a;
  for (int i = 0; i < 181; ++i) {
    a.bearings_rad.push_back((i - 90) * kPi / 180);
    a.ranges_m.push_back(a.max_range_m);  // no return anywhere
  }
  ScanMatchResult m;
  ASSERT_TRUE(
      MatchScans(a, a, Eigen::Vector3d::Zero(), ScanMatcherOptions(), &m).ok());
  EXPECT_EQ(m.outcome, ScanMatchOutcome::kTooFewPoints);
}

TEST(ScanMatcherTest, BadInputIsAnError) {
  const World w = Office();
  const LaserScan good = SimulateScan<std::function<double()>>(
      w, w.start, LaserOptions(), nullptr, nullptr);
  ScanMatchResult m;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const ScanMatcherOptions o;
  ASSERT_TRUE(MatchScans(good, good, zero, o, &m).ok());
  EXPECT_TRUE(m.ok());
  // Not exactly zero: neighbourhoods that reach round a corner give lines a
  // little off the wall (0.3 mm here), far below the noise-driven sigma.
  EXPECT_LT(m.T_a_b.norm(), 1e-3);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  LaserScan empty;
  Status s = MatchScans(empty, good, zero, o, &m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("empty"), std::string::npos) << s.message();
  EXPECT_FALSE(MatchScans(good, empty, zero, o, &m).ok());
  LaserScan bad = good;
  bad.ranges_m[100] = nan;
  s = MatchScans(good, bad, zero, o, &m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("beam 100"), std::string::npos) << s.message();
  bad = good;
  bad.bearings_rad[3] = nan;
  EXPECT_FALSE(MatchScans(bad, good, zero, o, &m).ok());
  bad = good;
  bad.bearings_rad.pop_back();
  EXPECT_FALSE(MatchScans(bad, good, zero, o, &m).ok());
  bad = good;
  bad.T_robot_sensor(0) = nan;
  EXPECT_FALSE(MatchScans(bad, good, zero, o, &m).ok());
  EXPECT_FALSE(MatchScans(good, good, Eigen::Vector3d(nan, 0, 0), o, &m).ok());
  ScanMatcherOptions invalid;
  invalid.min_correspondence_m = 1.0;  // above max_correspondence_m
  EXPECT_FALSE(MatchScans(good, good, zero, invalid, &m).ok());
  EXPECT_FALSE(MatchScans(good, good, zero, o, nullptr).ok());
  // +Inf ranges are no returns, not errors.
  bad = good;
  bad.ranges_m[100] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(MatchScans(good, bad, zero, o, &m).ok());
  // Absurd ranges with no range limit neither crash nor hang.
  bad = good;
  bad.max_range_m = std::numeric_limits<double>::infinity();
  bad.ranges_m[10] = 1e300;
  bad.ranges_m[20] = std::numeric_limits<double>::max();
  EXPECT_TRUE(MatchScans(bad, bad, zero, o, &m).ok());
  EXPECT_TRUE(m.ok());
}

// Three consecutive simulated scans with the Mines laser's 0.145 m offset.
struct SubmapFixture {
  std::vector<LaserScan> scans;
  std::vector<Eigen::Vector3d> poses;
  Eigen::Vector3d next_pose;
  LaserScan next;
};

SubmapFixture ThreeScans(const Eigen::Vector3d& sensor, int first = 20) {
  const World w = Office();
  LaserWorldRun run;
  EXPECT_TRUE(SimulateLaserWorld(w, LaserWorldOptions(), 1, &run).ok());
  internal::Rng rng(5, 3);
  auto g = [&rng]() { return rng.Gaussian(); };
  auto scan_at = [&](const Eigen::Vector3d& pose) {
    LaserScan s = SimulateScan(w, Compose<double>(pose, sensor), LaserOptions(),
                               &g, nullptr);
    s.T_robot_sensor = sensor;
    return s;
  };
  SubmapFixture f;
  for (int i = first; i < first + 3; ++i) {
    f.poses.push_back(run.true_poses[i]);
    f.scans.push_back(scan_at(run.true_poses[i]));
  }
  f.next_pose = run.true_poses[first + 3];
  f.next = scan_at(f.next_pose);
  return f;
}

TEST(ScanMatcherTest, SubmapScanPutsEachReturnWhereItsPoseSays) {
  // The Mines offset, plus a sideways offset and a yaw, so that a wrong
  // order of composition shows.
  const Eigen::Vector3d sensor(0.145, 0.02, 0.1);
  const SubmapFixture f = ThreeScans(sensor);
  LaserScan submap;
  ASSERT_TRUE(MakeSubmapScan(f.scans, f.poses, 1, 0, 2, &submap).ok());
  EXPECT_EQ(submap.T_robot_sensor, Eigen::Vector3d::Zero());
  ASSERT_EQ(submap.size(),
            f.scans[0].size() + f.scans[1].size() + f.scans[2].size() + 6);
  // The centre first, then the others nearest first, each after three
  // separating no-returns; every return at the world point its pose gives.
  int at = 0, returns = 0;
  for (const int j : {1, 0, 2}) {
    for (int sep = 0; j != 1 && sep < 3; ++sep) {
      EXPECT_FALSE(submap.IsReturn(at++));
    }
    const Eigen::Vector3d T_w_s = Compose<double>(f.poses[j], sensor);
    for (int i = 0; i < f.scans[j].size(); ++i, ++at) {
      ASSERT_EQ(submap.IsReturn(at), f.scans[j].IsReturn(i)) << j << " " << i;
      if (!f.scans[j].IsReturn(i)) continue;
      ++returns;
      const Eigen::Vector2d world =
          T_w_s.head<2>() + Rotation2(T_w_s(2)) * f.scans[j].Point(i);
      const Eigen::Vector2d expected =
          Rotation2(f.poses[1](2)).transpose() * (world - f.poses[1].head<2>());
      EXPECT_LT((submap.Point(at) - expected).norm(), 1e-9) << j << " " << i;
    }
  }
  EXPECT_GT(returns, 600);
}

TEST(ScanMatcherTest, SubmapMatchesLikeItsScansAndAtLeastAsWell) {
  // A one-scan submap (sensor at the robot centre) is that scan: the same
  // match to 1e-9. The first stretch of the run that is not a corridor.
  SubmapFixture f;
  Eigen::Vector3d truth, guess;
  const ScanMatcherOptions o;
  ScanMatchResult alone, as_submap;
  for (int first = 5; first < 60; first += 5) {
    f = ThreeScans(Eigen::Vector3d::Zero(), first);
    truth = Between<double>(f.poses[1], f.next_pose);
    guess = truth + Eigen::Vector3d(0.03, -0.02, 0.015);
    ASSERT_TRUE(MatchScans(f.scans[1], f.next, guess, o, &alone).ok());
    if (alone.ok()) break;
  }
  ASSERT_TRUE(alone.ok()) << ToString(alone.outcome);
  LaserScan one;
  ASSERT_TRUE(MakeSubmapScan(f.scans, f.poses, 1, 1, 1, &one).ok());
  ASSERT_TRUE(MatchScans(one, f.next, guess, o, &as_submap).ok());
  ASSERT_TRUE(as_submap.ok());
  EXPECT_LT((alone.T_a_b - as_submap.T_a_b).norm(), 1e-9);
  EXPECT_LT((alone.covariance - as_submap.covariance).norm(),
            1e-9 * alone.covariance.norm());
  EXPECT_EQ(alone.correspondences, as_submap.correspondences);
  // Three scans: as accurate (millimetres, within 3 sigma), and no fewer of
  // the new scan's points find a wall (to one point in a hundred: the
  // simulated walls are all seen already).
  LaserScan three;
  ASSERT_TRUE(MakeSubmapScan(f.scans, f.poses, 1, 0, 2, &three).ok());
  ScanMatchResult m;
  ASSERT_TRUE(MatchScans(three, f.next, guess, o, &m).ok());
  ASSERT_TRUE(m.ok()) << ToString(m.outcome);
  const Eigen::Vector3d e = Error(m.T_a_b, truth);
  EXPECT_LT(e.head<2>().norm(), 0.02);
  EXPECT_LT(std::abs(e(2)), 0.005);
  EXPECT_LT(e.dot(m.covariance.inverse() * e), ChiSquareQuantile(0.9973, 3));
  EXPECT_GE(m.inlier_fraction, alone.inlier_fraction - 0.01);
}

TEST(ScanMatcherTest, SubmapBadInputIsAnError) {
  const SubmapFixture f = ThreeScans(Eigen::Vector3d::Zero());
  LaserScan out;
  EXPECT_FALSE(MakeSubmapScan(f.scans, f.poses, 1, 2, 2, &out).ok());
  EXPECT_FALSE(MakeSubmapScan(f.scans, f.poses, 1, 0, 0, &out).ok());
  EXPECT_FALSE(MakeSubmapScan(f.scans, f.poses, 1, -1, 2, &out).ok());
  Status s = MakeSubmapScan(f.scans, f.poses, 1, 0, 3, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("0..3"), std::string::npos) << s.message();
  EXPECT_FALSE(MakeSubmapScan(f.scans, f.poses, 1, 0, 2, nullptr).ok());
  std::vector<Eigen::Vector3d> poses = f.poses;
  poses[2](2) = std::numeric_limits<double>::quiet_NaN();
  s = MakeSubmapScan(f.scans, poses, 1, 0, 2, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("scan 2"), std::string::npos) << s.message();
  std::vector<LaserScan> scans = f.scans;
  scans[0].ranges_m[7] = std::numeric_limits<double>::quiet_NaN();
  s = MakeSubmapScan(scans, f.poses, 1, 0, 2, &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("scan 0 beam 7"), std::string::npos)
      << s.message();
  // Scans without a return give a submap without one, not an error.
  scans = f.scans;
  for (LaserScan& scan : scans) {
    for (double& r : scan.ranges_m) r = std::numeric_limits<double>::infinity();
  }
  ASSERT_TRUE(MakeSubmapScan(scans, f.poses, 1, 0, 2, &out).ok());
  ScanMatchResult m;
  ASSERT_TRUE(
      MatchScans(out, f.next, Eigen::Vector3d::Zero(), ScanMatcherOptions(), &m)
          .ok());
  EXPECT_EQ(m.outcome, ScanMatchOutcome::kTooFewPoints);
}

TEST(ScanMatcherTest, FusionIsInformationWeightedAndChecksItsInput) {
  RelativePoseWithCovariance p, q, f;
  p.T_a_b = Eigen::Vector3d(1.0, 0.0, kPi - 0.01);
  p.covariance = Eigen::Vector3d(1.0, 4.0, 0.01).asDiagonal();
  q.T_a_b = Eigen::Vector3d(2.0, 1.0, -kPi + 0.01);  // 0.02 rad from p
  q.covariance = Eigen::Vector3d(3.0, 4.0, 0.01).asDiagonal();
  double m2 = 0;
  ASSERT_TRUE(FuseRelativePoses(p, q, &f, &m2).ok());
  // Scalar fusion per axis (diagonal covariances).
  EXPECT_NEAR(f.T_a_b(0), (1.0 / 1 + 2.0 / 3) / (1.0 / 1 + 1.0 / 3), 1e-12);
  EXPECT_NEAR(f.T_a_b(1), 0.5, 1e-12);
  EXPECT_NEAR(std::abs(f.T_a_b(2)), kPi, 1e-12);  // midway across the wrap
  EXPECT_NEAR(f.covariance(0, 0), 0.75, 1e-12);
  EXPECT_NEAR(f.covariance(2, 2), 0.005, 1e-12);
  EXPECT_NEAR(m2, 1.0 / 4 + 1.0 / 8 + 0.02 * 0.02 / 0.02, 1e-9);
  RelativePoseWithCovariance bad = q;
  bad.covariance(2, 2) = -1;
  EXPECT_FALSE(FuseRelativePoses(p, bad, &f, nullptr).ok());
  bad = q;
  bad.T_a_b(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(FuseRelativePoses(p, bad, &f, nullptr).ok());
  EXPECT_FALSE(FuseRelativePoses(p, q, nullptr, nullptr).ok());
}

}  // namespace
}  // namespace splam
