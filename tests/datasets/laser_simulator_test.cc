#include "datasets/laser_simulator.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "datasets/internal/rng.h"
#include "factors/motion_model.h"
#include "factors/se2.h"

namespace splam {
namespace {

World Box() {
  World w;
  EXPECT_TRUE(
      ParseWorld(
          "bounds -5 -5 5 5\nstart 0 0 0\n"
          "wall -5 -5 5 -5\nwall 5 -5 5 5\nwall 5 5 -5 5\nwall -5 5 -5 -5\n",
          "box", &w)
          .ok());
  return w;
}

TEST(LaserSimulatorTest, CastRayHitsTheNearestWall) {
  const World w = Box();
  int wall = -2;
  EXPECT_NEAR(CastRay(w, Eigen::Vector2d(1, 0), 0.0, &wall), 4.0, 1e-12);
  EXPECT_EQ(wall, 1);
  // At 45 degrees from (1, 0) the ray reaches x = 5 at y = 4 < 5.
  EXPECT_NEAR(CastRay(w, Eigen::Vector2d(1, 0), kPi / 4, &wall),
              4.0 * std::sqrt(2.0), 1e-9);
  EXPECT_EQ(wall, 1);
  World empty = w;
  empty.walls.clear();
  EXPECT_TRUE(std::isinf(CastRay(empty, Eigen::Vector2d::Zero(), 0.3, &wall)));
  EXPECT_EQ(wall, -1);
}

TEST(LaserSimulatorTest, NoiseFreeScanMatchesGeometry) {
  const World w = Box();
  LaserOptions opt;
  std::vector<int> hits;
  const Eigen::Vector3d pose(1.0, -2.0, 0.3);
  LaserScan scan = SimulateScan<double()>(w, pose, opt, nullptr, &hits);
  ASSERT_EQ(scan.size(), 361);
  EXPECT_NEAR(scan.bearings_rad.front(), -kPi / 2, 1e-12);
  EXPECT_NEAR(scan.bearings_rad.back(), kPi / 2, 1e-12);
  EXPECT_NEAR(scan.bearings_rad[1] - scan.bearings_rad[0], kPi / 360, 1e-12);
  for (int i = 0; i < scan.size(); ++i) {
    if (!scan.IsReturn(i)) {
      EXPECT_EQ(hits[i], -1);
      continue;
    }
    // Every return lies on its wall.
    const Eigen::Vector2d p = TransformPoint<double>(pose, scan.Point(i));
    const WorldWall& wall = w.walls[hits[i]];
    const Eigen::Vector2d l = WallLine(wall);
    EXPECT_NEAR(p.dot(Eigen::Vector2d(std::cos(l(0)), std::sin(l(0)))), l(1),
                1e-9);
  }
  // Looking at +x with heading 0.3: beam -0.3 points along +x to x = 5.
  int idx = static_cast<int>(std::round((-0.3 + kPi / 2) / (kPi / 360)));
  const double b = scan.bearings_rad[idx];
  EXPECT_NEAR(scan.ranges_m[idx], 4.0 / std::cos(b + 0.3), 1e-9);
}

TEST(LaserSimulatorTest, RangeNoiseHasTheStatedSigma) {
  const World w = Box();
  LaserOptions opt;
  opt.max_range_m = 20.0;
  internal::Rng rng(3, 1);
  auto g = [&rng]() { return rng.Gaussian(); };
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int k = 0; k < 50; ++k) {
    LaserScan noisy =
        SimulateScan(w, Eigen::Vector3d(0, 0, 0), opt, &g, nullptr);
    LaserScan clean = SimulateScan<double()>(w, Eigen::Vector3d(0, 0, 0), opt,
                                             nullptr, nullptr);
    for (int i = 0; i < noisy.size(); ++i) {
      const double e = noisy.ranges_m[i] - clean.ranges_m[i];
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // n = 18050: the sample sd is within 3 * sigma / sqrt(2n) of sigma.
  EXPECT_NEAR(sd, 0.02, 3 * 0.02 / std::sqrt(2.0 * n));
  EXPECT_NEAR(mean, 0.0, 4 * 0.02 / std::sqrt(1.0 * n));
}

bool Crosses(const Eigen::Vector2d& p, const Eigen::Vector2d& q,
             const WorldWall& w) {
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a(0) * b(1) - a(1) * b(0);
  };
  const double d1 = cross(w.b - w.a, p - w.a), d2 = cross(w.b - w.a, q - w.a);
  const double d3 = cross(q - p, w.a - p), d4 = cross(q - p, w.b - p);
  return d1 * d2 < 0 && d3 * d4 < 0;
}

TEST(LaserSimulatorTest, RobotDrivesTheOfficeWithoutCrossingWalls) {
  World w;
  ASSERT_TRUE(BuiltinWorld("office", &w).ok());
  LaserWorldOptions opt;
  LaserWorldRun run;
  ASSERT_TRUE(SimulateLaserWorld(w, opt, 7, &run).ok());
  EXPECT_EQ(run.scans.size(), 61u);  // step 0, then every 50 of 3000 steps
  EXPECT_EQ(run.odometry.size(), 60u);
  EXPECT_EQ(run.true_path.size(), 3001u);
  double path = 0;
  for (size_t k = 1; k < run.true_path.size(); ++k) {
    const Eigen::Vector2d p = run.true_path[k - 1].head<2>(),
                          q = run.true_path[k].head<2>();
    path += (q - p).norm();
    for (const WorldWall& wall : w.walls) {
      ASSERT_FALSE(Crosses(p, q, wall)) << "step " << k;
    }
  }
  EXPECT_GT(path, 40.0);  // at least one lap of the route
}

TEST(LaserSimulatorTest, OdometryNeesIsThree) {
  World w;
  ASSERT_TRUE(BuiltinWorld("divider", &w).ok());
  LaserWorldOptions opt;
  double nees = 0;
  int n = 0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    LaserWorldRun run;
    ASSERT_TRUE(SimulateLaserWorld(w, opt, seed, &run).ok());
    for (size_t i = 0; i < run.odometry.size(); ++i) {
      const Eigen::Vector3d truth =
          Between(run.true_poses[i], run.true_poses[i + 1]);
      Eigen::Vector3d e = truth - run.odometry[i].T_a_b;
      e(2) = WrapAngle(e(2));
      nees += e.dot(run.odometry[i].covariance.inverse() * e);
      ++n;
    }
  }
  // 600 edges: mean of chi2(3) has sd sqrt(6 / 600) = 0.1; allow 4 sd.
  EXPECT_NEAR(nees / n, 3.0, 0.4);
}

TEST(LaserSimulatorTest, RejectsBadOptions) {
  World w;
  ASSERT_TRUE(BuiltinWorld("office", &w).ok());
  LaserWorldOptions opt;
  opt.laser.num_beams = 1;
  LaserWorldRun run;
  Status s = SimulateLaserWorld(w, opt, 1, &run);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("num_beams"), std::string::npos);
  opt = LaserWorldOptions();
  w.waypoints.clear();
  EXPECT_FALSE(SimulateLaserWorld(w, opt, 1, &run).ok());
}

}  // namespace
}  // namespace splam
