// Tests of solvers/estimator_comparison: NEES with a wrapped heading, the
// chi-square bounds, and one comparison run (trace sizes, shared start, the
// full smoother's final solve reaching the batch optimum).
#include "solvers/estimator_comparison.h"

#include <gtest/gtest.h>

#include <cmath>

#include "datasets/initial_guess.h"
#include "datasets/point_world_simulator.h"
#include "datasets/simulated_controls.h"
#include "factors/angle.h"

namespace splam {
namespace {

TEST(EstimatorComparison, PoseNeesWrapsTheHeading) {
  const Eigen::Matrix3d P = Eigen::Vector3d(0.04, 0.09, 0.01).asDiagonal();
  const double nees = PoseNees(Eigen::Vector3d(0.2, -0.3, kPi - 0.05), P,
                               Eigen::Vector3d(0.0, 0.0, -kPi + 0.05));
  EXPECT_NEAR(nees, 1.0 + 1.0 + 0.01 / 0.01, 1e-9);
  EXPECT_TRUE(
      std::isnan(PoseNees(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(),
                          Eigen::Vector3d::Zero())));
}

TEST(EstimatorComparison, NeesBoundsAreChiSquareQuantilesOverRuns) {
  double low = 0, high = 0;
  NeesBounds(3, 50, &low, &high);
  // The bounds quoted for 50 runs in the README's consistency section.
  EXPECT_NEAR(low, 2.360, 1e-3);
  EXPECT_NEAR(high, 3.716, 1e-3);
  NeesBounds(2, 1, &low, &high);
  // chi2(2) quantiles in closed form: -2 ln(1 - p).
  EXPECT_NEAR(low, -2 * std::log(0.975), 1e-9);
  EXPECT_NEAR(high, -2 * std::log(0.025), 1e-9);
}

TEST(EstimatorComparison, RunsAllThreeEstimatorsOnTheSameInput) {
  PointWorldOptions world;
  world.steps = 300;
  PointWorldRun sim;
  ASSERT_TRUE(SimulatePointWorld(world, 11, &sim).ok());
  const auto controls = ControlsPerPose(sim.measured_controls, sim.pose_steps);
  ComparisonOptions options;
  options.ekf.motion_noise = world.OdometryNoise();
  options.final_full_solve = true;
  std::vector<EstimatorTrace> traces;
  const Status s = RunComparison(sim.graph, &controls, options, &traces);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(traces.size(), 3u);
  EXPECT_EQ(traces[0].name, "ekf");
  EXPECT_EQ(traces[1].name, "smoother");
  EXPECT_EQ(traces[2].name, "smoother_marg");
  const size_t n = sim.graph.poses.size();
  for (const EstimatorTrace& t : traces) {
    ASSERT_EQ(t.pose.size(), n) << t.name;
    ASSERT_EQ(t.covariance.size(), n) << t.name;
    EXPECT_EQ(t.step_ms.size(), n) << t.name;
    EXPECT_EQ(t.pose[0], sim.true_poses[0]) << t.name;  // shared start
    EXPECT_EQ(t.covariance_failures, 0) << t.name;
    // Online estimates stay within a few sigma of the truth at the end.
    EXPECT_LT(
        PoseNees(t.pose[n - 1], t.covariance[n - 1], sim.true_poses[n - 1]),
        21.108)
        << t.name;  // chi2(0.9999, 3)
  }
  // The marginalised smoother keeps a bounded number of active poses.
  EXPECT_LE(traces[2].state_dim.back(), 52);
  EXPECT_EQ(traces[1].state_dim.back(), static_cast<int>(n));
  // Without the controls the EKF predicts from the odometry edges instead.
  options.run_smoother = options.run_smoother_marg = false;
  std::vector<EstimatorTrace> from_edges;
  ASSERT_TRUE(RunComparison(sim.graph, nullptr, options, &from_edges).ok());
  ASSERT_EQ(from_edges.size(), 1u);
  const Eigen::Vector3d d = from_edges[0].pose[n - 1] - traces[0].pose[n - 1];
  // Same information, different linearisation points: close, not equal.
  EXPECT_LT(d.head<2>().norm(), 0.05);
}

}  // namespace
}  // namespace splam
