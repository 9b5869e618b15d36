#include "frontend/line_extraction.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "datasets/internal/rng.h"
#include "datasets/laser_simulator.h"
#include "factors/line_factor.h"
#include "factors/se2.h"
#include "tests/fuzz/harnesses.h"

namespace splam {
namespace {

World MakeWorld(const std::string& walls) {
  World w;
  Status s =
      ParseWorld("bounds -20 -20 20 20\nstart 0 0 0\n" + walls, "test", &w);
  EXPECT_TRUE(s.ok()) << s.message();
  return w;
}

// The true robot-frame line of every world line seen from `pose`.
std::vector<Eigen::Vector2d> TrueLines(const World& w,
                                       const Eigen::Vector3d& pose) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& l : w.lines)
    out.push_back(ObserveLine<double>(pose, l));
  return out;
}

TEST(LineExtractionTest, RecoversTheWallsOfARoomWithinThreeSigma) {
  const World w = MakeWorld(
      "wall -3 -4 5 -4\nwall 5 -4 5 3\nwall 5 3 -3 3\nwall -3 3 -3 -4\n");
  internal::Rng rng(42, 1);
  auto g = [&rng]() { return rng.Gaussian(); };
  LaserOptions laser;
  const Eigen::Vector3d pose(0.3, -0.2, 0.4);
  int matched = 0, within = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const LaserScan scan = SimulateScan(w, pose, laser, &g, nullptr);
    std::vector<LineObservation> lines;
    ASSERT_TRUE(ExtractLines(scan, LineExtractionOptions(), &lines).ok());
    const auto truth = TrueLines(w, pose);
    // Heading 0.4 rad, +-90 deg: the walls x = 5, y = 3 and y = -4 are in
    // view; x = -3 is behind the robot.
    ASSERT_EQ(lines.size(), 3u) << "trial " << trial;
    for (const LineObservation& l : lines) {
      double best = 1e9;
      for (const Eigen::Vector2d& t : truth) {
        Eigen::Vector2d e = l.line - t;
        e(0) = WrapAngle(e(0));
        best = std::min(best, e.dot(l.covariance.inverse() * e));
      }
      ++matched;
      // 3 sigma in 2 dof: chi2(0.9973, 2) = 11.83.
      if (best < 11.83) ++within;
      EXPECT_LT(best, 25.0);  // never far off
      // End points lie on the extracted line.
      const Eigen::Vector2d n(std::cos(l.line(0)), std::sin(l.line(0)));
      EXPECT_NEAR(n.dot(l.endpoint_a), l.line(1), 1e-9);
      EXPECT_NEAR(n.dot(l.endpoint_b), l.line(1), 1e-9);
    }
  }
  // 150 lines; at 3 sigma (0.27 % each) at most 3 may fall outside by chance.
  EXPECT_GE(within, matched - 3);
}

TEST(LineExtractionTest, CovarianceIsCalibratedOverFiveHundredScans) {
  // One oblique wall to the front left, seen from a fixed pose: its foot
  // point is off the observed segment, so alpha and d are correlated.
  const World w = MakeWorld("wall 1 2 6 3.5\n");
  const Eigen::Vector3d pose(0, 0, 0);
  const Eigen::Vector2d truth = ObserveLine<double>(pose, w.lines[0]);
  internal::Rng rng(5, 9);
  auto g = [&rng]() { return rng.Gaussian(); };
  LaserOptions laser;
  const int n = 500;
  std::vector<Eigen::Vector2d> errors;
  Eigen::Matrix2d predicted = Eigen::Matrix2d::Zero();
  double nees = 0;
  for (int k = 0; k < n; ++k) {
    const LaserScan scan = SimulateScan(w, pose, laser, &g, nullptr);
    std::vector<LineObservation> lines;
    ASSERT_TRUE(ExtractLines(scan, LineExtractionOptions(), &lines).ok());
    ASSERT_EQ(lines.size(), 1u) << "scan " << k;
    Eigen::Vector2d e = lines[0].line - truth;
    e(0) = WrapAngle(e(0));
    errors.push_back(e);
    predicted += lines[0].covariance / n;
    nees += e.dot(lines[0].covariance.inverse() * e) / n;
  }
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& e : errors) mean += e / n;
  Eigen::Matrix2d sample = Eigen::Matrix2d::Zero();
  for (const auto& e : errors)
    sample += (e - mean) * (e - mean).transpose() / (n - 1);
  // Variances within 15 % (the sample variance of 500 draws has a relative
  // sd of 6.3 %), correlation within 0.1.
  EXPECT_NEAR(sample(0, 0) / predicted(0, 0), 1.0, 0.15);
  EXPECT_NEAR(sample(1, 1) / predicted(1, 1), 1.0, 0.15);
  const double rho_s = sample(0, 1) / std::sqrt(sample(0, 0) * sample(1, 1));
  const double rho_p =
      predicted(0, 1) / std::sqrt(predicted(0, 0) * predicted(1, 1));
  EXPECT_NEAR(rho_s, rho_p, 0.1);
  EXPECT_GT(std::abs(rho_p), 0.3);  // the test exercises the off-diagonal term
  // No bias beyond 4 standard errors.
  EXPECT_LT(std::abs(mean(0)), 4 * std::sqrt(predicted(0, 0) / n));
  EXPECT_LT(std::abs(mean(1)), 4 * std::sqrt(predicted(1, 1) / n));
  // Mean NEES of chi2(2) over 500 draws: 2 +- 4 * 0.089.
  EXPECT_NEAR(nees, 2.0, 0.36);
}

TEST(LineExtractionTest, CovarianceMatchesTheRangeModelInformation) {
  // Independent check of eq. 5.16: numeric Jacobian of r = d / cos(a - th).
  LaserScan scan;
  const double alpha = 0.3, d = 2.0;
  for (int i = 0; i < 40; ++i) {
    const double th = -0.4 + 0.02 * i;
    scan.bearings_rad.push_back(th);
    scan.ranges_m.push_back(d / std::cos(alpha - th));
  }
  LineExtractionOptions opt;
  LineObservation l;
  ASSERT_TRUE(FitLine(scan, 0, 39, opt, &l));
  EXPECT_NEAR(l.line(0), alpha, 1e-9);
  EXPECT_NEAR(l.line(1), d, 1e-9);
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
  for (double th : scan.bearings_rad) {
    const double h = 1e-6;
    Eigen::Vector2d j(
        (d / std::cos(alpha + h - th) - d / std::cos(alpha - h - th)) / (2 * h),
        ((d + h) / std::cos(alpha - th) - (d - h) / std::cos(alpha - th)) /
            (2 * h));
    info += j * j.transpose() / (opt.sigma_range_m * opt.sigma_range_m);
  }
  const Eigen::Matrix2d expected = info.inverse();
  EXPECT_LT((l.covariance - expected).norm(), 1e-6 * expected.norm());
}

TEST(LineExtractionTest, SplitsCornersAndGapsAndFiltersShortLines) {
  // An L corner and a collinear wall broken by a 1 m doorway.
  const World w = MakeWorld("wall 3 -5 3 0\nwall 3 0 -5 0.0001\n");
  LaserOptions laser;
  const LaserScan scan = SimulateScan<double()>(w, Eigen::Vector3d(0, -2, 0.6),
                                                laser, nullptr, nullptr);
  std::vector<LineObservation> lines;
  ASSERT_TRUE(ExtractLines(scan, LineExtractionOptions(), &lines).ok());
  ASSERT_EQ(lines.size(), 2u);
  const World gap = MakeWorld("wall 4 -6 4 -0.5\nwall 4 0.5 4 6\n");
  const LaserScan s2 = SimulateScan<double()>(gap, Eigen::Vector3d(0, 0, 0),
                                              laser, nullptr, nullptr);
  ASSERT_TRUE(ExtractLines(s2, LineExtractionOptions(), &lines).ok());
  ASSERT_EQ(lines.size(), 2u);  // two segments of the same infinite line
  EXPECT_NEAR(lines[0].line(1), 4.0, 1e-6);
  EXPECT_NEAR(lines[1].line(1), 4.0, 1e-6);
  LineExtractionOptions strict;
  strict.min_length_m = 6.0;  // each piece is 5.5 m long
  ASSERT_TRUE(ExtractLines(s2, strict, &lines).ok());
  EXPECT_TRUE(lines.empty());
}

TEST(LineExtractionTest, SensorOffsetMovesLineAndCovariance) {
  const World w = MakeWorld("wall 4 -6 2 6\n");
  LaserOptions laser;
  const Eigen::Vector3d T_robot_sensor(0.145, 0.02, 0.1);
  const Eigen::Vector3d T_w_robot(0.5, 0.3, -0.2);
  const Eigen::Vector3d T_w_sensor = Compose(T_w_robot, T_robot_sensor);
  LaserScan scan =
      SimulateScan<double()>(w, T_w_sensor, laser, nullptr, nullptr);
  scan.T_robot_sensor = T_robot_sensor;
  std::vector<LineObservation> lines;
  ASSERT_TRUE(ExtractLines(scan, LineExtractionOptions(), &lines).ok());
  ASSERT_EQ(lines.size(), 1u);
  const Eigen::Vector2d expected = ObserveLine<double>(T_w_robot, w.lines[0]);
  EXPECT_NEAR(WrapAngle(lines[0].line(0) - expected(0)), 0.0, 1e-9);
  EXPECT_NEAR(lines[0].line(1), expected(1), 1e-9);
  // Covariance: J Sigma J^T with J from finite differences of LineToWorld.
  LaserScan in_sensor = scan;
  in_sensor.T_robot_sensor.setZero();
  std::vector<LineObservation> raw;
  ASSERT_TRUE(ExtractLines(in_sensor, LineExtractionOptions(), &raw).ok());
  ASSERT_EQ(raw.size(), 1u);
  Eigen::Matrix2d j;
  for (int c = 0; c < 2; ++c) {
    Eigen::Vector2d dp = Eigen::Vector2d::Zero();
    dp(c) = 1e-6;
    Eigen::Vector2d diff =
        LineToWorld<double>(T_robot_sensor, raw[0].line + dp) -
        LineToWorld<double>(T_robot_sensor, raw[0].line - dp);
    diff(0) = WrapAngle(diff(0));
    j.col(c) = diff / 2e-6;
  }
  const Eigen::Matrix2d expected_cov = j * raw[0].covariance * j.transpose();
  EXPECT_LT((lines[0].covariance - expected_cov).norm(),
            1e-6 * expected_cov.norm());
}

TEST(LineExtractionTest, BadInputIsAnError) {
  LaserScan scan;
  scan.bearings_rad = {0.0, 0.1};
  scan.ranges_m = {1.0};
  std::vector<LineObservation> lines;
  Status s = ExtractLines(scan, LineExtractionOptions(), &lines);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("2 bearings but 1 ranges"), std::string::npos);
  LineExtractionOptions bad;
  bad.sigma_range_m = -1;
  scan.ranges_m = {1.0, 1.0};
  s = ExtractLines(scan, bad, &lines);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("sigma_range_m"), std::string::npos);
  // NaN ranges are not returns; an all-NaN scan has no lines.
  scan.ranges_m = {std::nan(""), std::nan("")};
  ASSERT_TRUE(ExtractLines(scan, LineExtractionOptions(), &lines).ok());
  EXPECT_TRUE(lines.empty());
}

// Every line has a positive definite covariance (finite Cholesky factor,
// positive determinant) and both end beams' points within 3 sigma_r of it.
void ExpectWellFormed(const LaserScan& scan,
                      const LineExtractionOptions& options,
                      const std::vector<LineObservation>& lines) {
  for (const LineObservation& o : lines) {
    SCOPED_TRACE("beams " + std::to_string(o.first_beam) + ".." +
                 std::to_string(o.last_beam));
    const Eigen::LLT<Eigen::Matrix2d> llt(o.covariance);
    EXPECT_EQ(llt.info(), Eigen::Success);
    EXPECT_TRUE(Eigen::Matrix2d(llt.matrixL()).allFinite());
    EXPECT_GT(o.covariance.determinant(), 0.0);
    const Eigen::Vector2d normal(std::cos(o.line(0)), std::sin(o.line(0)));
    for (int beam : {o.first_beam, o.last_beam}) {
      const Eigen::Vector2d p =
          TransformPoint<double>(scan.T_robot_sensor, scan.Point(beam));
      EXPECT_LE(std::abs(normal.dot(p) - o.line(1)),
                3.0 * options.sigma_range_m + 1e-9)
          << "end beam " << beam << " is off its line";
    }
  }
}

// Fuzz bug 9: points that share a bearing give a rank-one information
// matrix whose determinant can round to a positive number; such a fit is
// rejected instead of returning a covariance that is not positive definite.
TEST(LineExtractionTest, CoincidentPointsGiveNoLine) {
  LineExtractionOptions options;
  options.min_points = 2;
  options.min_length_m = 0.0;
  // Equal bearings, and bearings 1e-10 rad apart (a 0.6 nm "line" whose
  // information has a reciprocal condition number of ~1e-20).
  for (double spacing : {0.0, 1e-10}) {
    LaserScan scan;
    for (int i = 0; i < 4; ++i) {
      scan.bearings_rad.push_back(0.3 + i * spacing);
      scan.ranges_m.push_back(2.0);
    }
    for (int iterations : {0, 1, 3, 8}) {
      SCOPED_TRACE("spacing " + std::to_string(spacing) + ", iterations " +
                   std::to_string(iterations));
      options.gauss_newton_iterations = iterations;
      LineObservation line;
      EXPECT_FALSE(FitLine(scan, 0, 3, options, &line));
      std::vector<LineObservation> lines;
      ASSERT_TRUE(ExtractLines(scan, options, &lines).ok());
      EXPECT_TRUE(lines.empty());
    }
  }
}

// The scans the line extraction fuzzer found bugs 8 (an end point 0.3 m off
// its line, sigma_r = 2 cm) and 9 (a zero-length line and a 2-point line of
// one bearing, with covariances that fail LLT) with, decoded as the fuzzer
// does (tests/fuzz/harnesses.h).
TEST(LineExtractionTest, FuzzFoundScansGiveWellFormedLines) {
  const std::filesystem::path dir = std::filesystem::path(SPLAM_SOURCE_DIR) /
                                    "tests/fuzz/regressions/line_extraction";
  int scans = 0;
  for (const char* name : {"end_point_0.3m_off_its_line.bin",
                           "coincident_points_singular_covariance.bin",
                           "two_point_line_singular_covariance.bin"}) {
    SCOPED_TRACE(name);
    std::ifstream in(dir / name, std::ios::binary);
    ASSERT_TRUE(in.good());
    const std::string bytes((std::istreambuf_iterator<char>(in)),
                            std::istreambuf_iterator<char>());
    LaserScan scan;
    LineExtractionOptions options;
    fuzz::DecodeLineExtractionInput(bytes, &scan, &options);
    std::vector<LineObservation> lines;
    ASSERT_TRUE(ExtractLines(scan, options, &lines).ok());
    ExpectWellFormed(scan, options, lines);
    ++scans;
  }
  EXPECT_EQ(scans, 3);
}

// The line through two points (alpha, d with d >= 0, alpha in (-pi, pi]).
Eigen::Vector2d LineThrough(const Eigen::Vector2d& p,
                            const Eigen::Vector2d& q) {
  const Eigen::Vector2d u = (q - p).normalized();
  Eigen::Vector2d n(-u(1), u(0));
  if (n.dot(p) < 0) n = -n;
  return Eigen::Vector2d(std::atan2(n(1), n(0)), n.dot(p));
}

// WallDeviationCovariance is s^2 J J^T with J the Jacobian of the line
// through the two end points, each offset along the line's normal: checked
// against central differences of the exact two-point line, for segments on
// both sides of the foot point, either end-point order, short and long.
TEST(WallDeviationCovarianceTest, MatchesTheNumericJacobianOfTheEndPointLine) {
  internal::Rng rng(11, 3);
  auto g = [&rng]() { return rng.Gaussian(); };
  const double s = 0.02, h = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const double alpha = WrapAngle(3.0 * g());
    const double d = 0.2 + std::abs(3.0 * g());
    const Eigen::Vector2d n(std::cos(alpha), std::sin(alpha));
    const Eigen::Vector2d u(-n(1), n(0));
    const double ta = 4.0 * g();
    const double tb = ta + (trial % 2 ? 1.0 : -1.0) * (0.3 + std::abs(3 * g()));
    const Eigen::Vector2d a = d * n + ta * u, b = d * n + tb * u;
    const Eigen::Vector2d line(alpha, d);
    Eigen::Matrix2d j;
    for (int e = 0; e < 2; ++e) {
      const Eigen::Vector2d da =
          e == 0 ? Eigen::Vector2d(h * n) : Eigen::Vector2d::Zero();
      const Eigen::Vector2d db =
          e == 1 ? Eigen::Vector2d(h * n) : Eigen::Vector2d::Zero();
      const Eigen::Vector2d plus = LineThrough(a + da, b + db);
      const Eigen::Vector2d minus = LineThrough(a - da, b - db);
      j(0, e) = WrapAngle(plus(0) - minus(0)) / (2 * h);
      j(1, e) = (plus(1) - minus(1)) / (2 * h);
    }
    const Eigen::Matrix2d expected = s * s * j * j.transpose();
    const Eigen::Matrix2d got = WallDeviationCovariance(line, a, b, s);
    EXPECT_LT((got - expected).norm(), 1e-6 * expected.norm() + 1e-12)
        << "trial " << trial << "\n"
        << got << "\nvs\n"
        << expected;
    EXPECT_LT((got - WallDeviationCovariance(line, b, a, s)).norm(), 1e-15);
    const double length = std::abs(tb - ta);
    EXPECT_NEAR(got(0, 0), 2 * s * s / (length * length), 1e-12);
    EXPECT_NEAR(got(1, 1), s * s * (ta * ta + tb * tb) / (length * length),
                1e-12 * (1 + got(1, 1)));
    EXPECT_GT(got.determinant(), 0) << "two independent offsets: full rank";
  }
  EXPECT_EQ(
      WallDeviationCovariance(Eigen::Vector2d(0.3, 2.0), Eigen::Vector2d(1, 0),
                              Eigen::Vector2d(0, 1), 0.0),
      Eigen::Matrix2d::Zero());
  // A zero-length segment is floored at 1 mm, not divided by zero.
  const Eigen::Matrix2d degenerate =
      WallDeviationCovariance(Eigen::Vector2d(0.0, 2.0), Eigen::Vector2d(2, 1),
                              Eigen::Vector2d(2, 1), 0.02);
  EXPECT_TRUE(degenerate.allFinite());
  EXPECT_NEAR(degenerate(0, 0), 2 * 0.02 * 0.02 / 1e-6, 1e-9);
}

}  // namespace
}  // namespace splam
