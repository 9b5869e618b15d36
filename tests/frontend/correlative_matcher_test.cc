#include "frontend/correlative_matcher.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "factors/angle.h"
#include "factors/se2.h"
#include "tests/frontend/office_scans.h"

namespace splam {
namespace {

using CorrelativeMatcherTest = OfficeScansTest;

// Scan b is taken 1.6 m and 12 deg away from scan a; the guess says they
// were taken at the same pose, far outside ICP's 0.5 m gate. Wherever the
// peak is unambiguous by the loop closer's rule (the best score away from it
// at most 0.85 of it) it is the truth to within a cell and an angular step;
// corridor views may be ambiguous, but most views are found.
TEST_F(CorrelativeMatcherTest, FindsAnOffsetFarBeyondIcpsBasin) {
  const Eigen::Vector3d offset(1.2, -1.05, 12.0 * kPi / 180.0);
  int tried = 0, found = 0, unambiguous = 0;
  for (size_t i = 2; i < route_.size(); i += 9) {
    ++tried;
    const Eigen::Vector3d a = route_[i];
    const Eigen::Vector3d b = Compose<double>(a, offset);
    CorrelativeMatchResult r;
    ASSERT_TRUE(CorrelativeMatch(Scan(a), Scan(b), Eigen::Vector3d::Zero(),
                                 CorrelativeMatcherOptions(), &r)
                    .ok());
    EXPECT_GT(r.points, 20);
    EXPECT_GT(r.rotations, 40);
    Eigen::Vector3d e = r.T_a_b - offset;
    e(2) = WrapAngle(e(2));
    const bool right = e.head<2>().norm() < 0.08 && std::abs(e(2)) < 0.02;
    found += right;
    if (r.second_score <= 0.85 * r.score) {
      ++unambiguous;
      EXPECT_TRUE(right) << "view " << i << ": error " << e.transpose();
      EXPECT_GT(r.score, 0.5) << i;
    }
  }
  EXPECT_GE(tried, 6);
  EXPECT_GE(unambiguous, 2);
  EXPECT_GE(found, tried / 2) << "most office views are not corridors";
}

// The branch and bound is exact: any coarse factor gives the maximum that
// coarse factor 1 gives (its bounds are the scores themselves, so its first
// block is the maximum).
TEST_F(CorrelativeMatcherTest, BranchAndBoundEqualsExhaustiveSearch) {
  const Eigen::Vector3d a = route_[10];
  const Eigen::Vector3d b = Compose<double>(a, Eigen::Vector3d(0.4, 0.3, -0.1));
  const LaserScan sa = Scan(a), sb = Scan(b);
  CorrelativeMatcherOptions o;
  o.window_xy_m = 0.8;
  o.window_theta_rad = 0.2;
  o.coarse_factor = 1;
  CorrelativeMatchResult exhaustive;
  ASSERT_TRUE(
      CorrelativeMatch(sa, sb, Eigen::Vector3d(0.1, 0.1, 0.0), o, &exhaustive)
          .ok());
  for (int k : {2, 4, 8}) {
    o.coarse_factor = k;
    CorrelativeMatchResult r;
    ASSERT_TRUE(
        CorrelativeMatch(sa, sb, Eigen::Vector3d(0.1, 0.1, 0.0), o, &r).ok());
    EXPECT_NEAR(r.score, exhaustive.score, 1e-9) << "K = " << k;
    EXPECT_NEAR(r.second_score, exhaustive.second_score, 1e-9) << "K = " << k;
    EXPECT_LT((r.T_a_b - exhaustive.T_a_b).norm(), 1e-9) << "K = " << k;
    EXPECT_GT(r.fine_evaluations, 0) << "K = " << k;
  }
}

// Returns of a straight wall pair (a corridor 2 m wide, 10 m long) seen
// from `x` along it.
LaserScan Corridor(double x) {
  LaserScan s;
  s.max_range_m = 30.0;
  for (int i = -60; i <= 60; ++i) {
    for (double y : {-1.0, 1.0}) {
      const Eigen::Vector2d p(-5.0 + 0.1 * i / 1.2 - x, y);
      s.bearings_rad.push_back(std::atan2(p.y(), p.x()));
      s.ranges_m.push_back(p.norm());
    }
  }
  return s;
}

// Sliding along a corridor changes nothing: the best score away from the
// peak equals the peak's, which is what callers reject.
TEST(CorrelativeMatcherCorridorTest, ACorridorIsAmbiguous) {
  CorrelativeMatchResult r;
  ASSERT_TRUE(CorrelativeMatch(Corridor(0.0), Corridor(1.0),
                               Eigen::Vector3d::Zero(),
                               CorrelativeMatcherOptions(), &r)
                  .ok());
  EXPECT_GT(r.score, 0.8);
  EXPECT_GT(r.second_score, 0.95 * r.score);
}

TEST(CorrelativeMatcherCorridorTest, BadInputIsAnError) {
  const LaserScan good = Corridor(0.0);
  CorrelativeMatchResult r;
  LaserScan empty;
  EXPECT_FALSE(CorrelativeMatch(empty, good, Eigen::Vector3d::Zero(),
                                CorrelativeMatcherOptions(), &r)
                   .ok());
  LaserScan nan = good;
  nan.ranges_m[3] = std::numeric_limits<double>::quiet_NaN();
  const Status s = CorrelativeMatch(good, nan, Eigen::Vector3d::Zero(),
                                    CorrelativeMatcherOptions(), &r);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("correlative matching: scan b beam 3"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(CorrelativeMatch(good, good, Eigen::Vector3d(0, std::nan(""), 0),
                                CorrelativeMatcherOptions(), &r)
                   .ok());
  EXPECT_FALSE(CorrelativeMatch(good, good, Eigen::Vector3d::Zero(),
                                CorrelativeMatcherOptions(), nullptr)
                   .ok());
  CorrelativeMatcherOptions bad;
  bad.resolution_m = 0.0;
  EXPECT_FALSE(
      CorrelativeMatch(good, good, Eigen::Vector3d::Zero(), bad, &r).ok());
  bad = CorrelativeMatcherOptions();
  bad.min_angular_step_rad = 1.0;  // above the max step
  EXPECT_FALSE(
      CorrelativeMatch(good, good, Eigen::Vector3d::Zero(), bad, &r).ok());
  // Windows whose sizes would overflow an int or the memory are refused.
  for (int k = 0; k < 2; ++k) {
    bad = CorrelativeMatcherOptions();
    if (k == 0) bad.window_xy_m = 1e9;
    if (k == 1) bad.min_angular_step_rad = bad.max_angular_step_rad = 1e-7;
    const Status huge =
        CorrelativeMatch(good, good, Eigen::Vector3d::Zero(), bad, &r);
    ASSERT_FALSE(huge.ok()) << k;
    EXPECT_NE(huge.message().find("needs more than max_cells"),
              std::string::npos)
        << huge.message();
  }
  // A small search over a field too large: 10 m x 2 m of walls at 5 cm.
  bad = CorrelativeMatcherOptions();
  bad.window_xy_m = 0.1;
  bad.window_theta_rad = 0.0;
  bad.max_cells = 5000;
  const Status big =
      CorrelativeMatch(good, good, Eigen::Vector3d::Zero(), bad, &r);
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.message().find("cells, more than 5000"), std::string::npos)
      << big.message();
  // No returns in b: not an error, nothing matched.
  LaserScan none = good;
  for (double& range : none.ranges_m) range = 0.0;
  ASSERT_TRUE(CorrelativeMatch(good, none, Eigen::Vector3d::Zero(),
                               CorrelativeMatcherOptions(), &r)
                  .ok());
  EXPECT_EQ(r.points, 0);
  EXPECT_EQ(r.score, 0.0);
}

}  // namespace
}  // namespace splam
