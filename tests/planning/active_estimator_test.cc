// The active loop's estimators (planning/active_estimator.h): the smoother's
// belief against the EKF's on the same run, its consistency in the closed
// loop, bad input.
#include "planning/active_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "factors/chi_square.h"
#include "planning/active_slam_loop.h"

namespace splam {
namespace {

ActivePreset AttractorPreset() {
  ActivePreset preset;
  EXPECT_TRUE(GetActivePreset("ch4-attractor", &preset).ok());
  return preset;
}

ActiveRunResult RunLoop(const ActivePreset& preset, const ActiveWorld& world,
                        const std::string& planner,
                        const std::string& estimator, const std::string& marg,
                        int steps, uint32_t seed) {
  ActiveRunOptions o;
  o.setup = preset.planner_setup;
  o.planner = planner;
  o.steps = steps;
  o.seed = seed;
  o.estimator.name = estimator;
  EXPECT_TRUE(
      ParseMarginalizationPolicy(marg, &o.estimator.marginalization).ok());
  ActiveRunResult r;
  const Status s = RunActiveSlam(world, o, &r);
  EXPECT_TRUE(s.ok()) << estimator << ": " << s.message();
  return r;
}

TEST(ActiveEstimatorTest, UnknownEstimatorIsAnErrorNamingTheKnownOnes) {
  ActiveEstimatorOptions o;
  o.name = "ukf";
  std::unique_ptr<ActiveEstimator> e;
  const Status s = CreateActiveEstimator(o, &e);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("smoother"), std::string::npos) << s.message();
  o.name = "smoother";
  o.marginalization.lag = 0;
  EXPECT_FALSE(CreateActiveEstimator(o, &e).ok());
}

TEST(ActiveEstimatorTest, BadObservationIsRefusedAndTheBeliefKept) {
  ActiveEstimatorOptions o;
  o.name = "smoother";
  o.motion_noise.sigma_v_mps = 0.03;
  o.motion_noise.sigma_omega_radps = 0.05;
  std::unique_ptr<ActiveEstimator> e;
  ASSERT_TRUE(CreateActiveEstimator(o, &e).ok());
  ASSERT_TRUE(e->Initialize(Eigen::Vector3d::Zero()).ok());
  EkfObservation good;
  good.z = Eigen::Vector2d(3.0, 0.2);
  good.covariance = Eigen::Vector2d(0.04, 3e-4).asDiagonal();
  good.landmark = 7;
  ASSERT_TRUE(e->Observe({good}).ok());
  ASSERT_EQ(e->NumFeatures(), 1);
  const Eigen::VectorXd mean = e->mean();
  const Eigen::MatrixXd cov = e->covariance();

  EkfObservation nan = good;
  nan.landmark = 8;
  nan.z(0) = std::numeric_limits<double>::quiet_NaN();
  EkfObservation not_pd = good;
  not_pd.landmark = 9;
  not_pd.covariance(1, 1) = -1.0;
  for (const EkfObservation& bad : {nan, not_pd}) {
    const Status s = e->Observe({good, bad});
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("landmark " + std::to_string(bad.landmark)),
              std::string::npos)
        << s.message();
    EXPECT_EQ(e->mean(), mean);  // nothing was added
    EXPECT_EQ(e->covariance(), cov);
  }
  UnicycleControl u{0.2, std::numeric_limits<double>::infinity(), 0.4};
  EXPECT_FALSE(e->Step(u, {good}).ok());
  EXPECT_EQ(e->mean(), mean);
  // Still usable afterwards.
  u.omega_radps = 0.1;
  ASSERT_TRUE(e->Step(u, {good}).ok());
  EXPECT_EQ(e->NumFeatures(), 1);
  EXPECT_LT(e->covariance()(3, 3), cov(3, 3));  // seen twice: more certain
}

// Same world, same noise streams and the fixed control: both estimators see
// exactly the same measurements. While the robot sees only the features that
// were in view at the start (known relative to the known start pose), the
// problem is nearly linear and the beliefs must agree closely. Later they
// part: seed 2 finds new features at steps 28-72 with a heading sigma of
// 0.12 rad, and the EKF's heading variance then falls from 0.0155 to 0.006
// before any old feature is seen again, while the smoother's stays at 0.0155
// until the start features return (step 99). That is the EKF's known spurious
// heading information (each re-observation linearised at a different
// estimate); the smoother relinearises and gains none. So the later steps
// are compared only for the estimate, loosely.
TEST(ActiveEstimatorTest, SmootherBeliefMatchesTheEkfOnTheSameRun) {
  const ActivePreset preset = AttractorPreset();
  ActiveWorld world;
  ASSERT_TRUE(MakeActiveWorld(preset, 2, &world).ok());
  const int steps = 120;
  const ActiveRunResult ekf =
      RunLoop(preset, world, "fixed", "ekf", "full", steps, 2);
  const ActiveRunResult smoother =
      RunLoop(preset, world, "fixed", "smoother", "full", steps, 2);
  ASSERT_EQ(ekf.records.size(), smoother.records.size());
  ASSERT_EQ(ekf.feature_ids, smoother.feature_ids);
  ASSERT_GE(ekf.features_found, 5);
  double early_trace = 0.0, early_sigma = 0.0, late_sigma = 0.0;
  int early_steps = 0;
  for (int t = 0; t < steps; ++t) {
    const ActiveStepRecord& a = ekf.records[t];
    const ActiveStepRecord& b = smoother.records[t];
    ASSERT_EQ(a.true_pose, b.true_pose) << "step " << t;  // same controls
    ASSERT_EQ(a.features, b.features) << "step " << t;
    // Mahalanobis distance between the two pose estimates (x, y) under the
    // smoother's covariance.
    const Eigen::Vector2d d =
        a.estimated_pose.head<2>() - b.estimated_pose.head<2>();
    const Eigen::Matrix2d P = b.pose_covariance.topLeftCorner<2, 2>();
    const double sigma = std::sqrt(d.dot(P.ldlt().solve(d)));
    if (a.features == ekf.records[0].features) {
      ++early_steps;
      early_trace = std::max(early_trace,
                             std::abs(a.trace_per_row / b.trace_per_row - 1.0));
      early_sigma = std::max(early_sigma, sigma);
    } else {
      late_sigma = std::max(late_sigma, sigma);
    }
  }
  // Steps 60-98 of seed 2: new features only. The smoother gains no heading
  // information there (none exists without an old feature); the EKF does.
  const double ekf_60 = ekf.records[60].pose_covariance(2, 2);
  const double smoother_60 = smoother.records[60].pose_covariance(2, 2);
  for (int t = 61; t < 99; ++t) {
    EXPECT_GT(smoother.records[t].pose_covariance(2, 2), 0.95 * smoother_60)
        << "step " << t;
  }
  EXPECT_LT(ekf.records[90].pose_covariance(2, 2), 0.5 * ekf_60);
  EXPECT_GE(early_steps, 20);
  EXPECT_LT(early_trace, 0.01);
  EXPECT_LT(early_sigma, 0.1);
  EXPECT_LT(late_sigma, 1.5);
  EXPECT_GT(late_sigma, early_sigma);  // they do part
}

// The closed loop with the smoother (MPC, so the path depends on the belief):
// at the end of each trial the NEES of the whole belief (pose and every
// feature) summed over trials is chi-square with the summed dimensions; it
// must lie inside the two-sided 99 % bounds. Also the per-step pose NEES
// average over trials is recorded and must be near 3.
TEST(ActiveEstimatorTest, SmootherInTheLoopIsConsistent) {
  const ActivePreset preset = AttractorPreset();
  const int trials = 12, steps = 150;
  for (const char* marg : {"full", "lag:20"}) {
    double nees = 0.0, pose_nees = 0.0;
    int dof = 0;
    for (int k = 0; k < trials; ++k) {
      const uint32_t seed = 100 + k;
      ActiveWorld world;
      ASSERT_TRUE(MakeActiveWorld(preset, seed, &world).ok());
      const ActiveRunResult r =
          RunLoop(preset, world, "mpc", "smoother", marg, steps, seed);
      ASSERT_GT(r.final_nees_dof, 0) << marg;
      nees += r.final_nees;
      dof += r.final_nees_dof;
      pose_nees += r.mean_pose_nees / trials;
      EXPECT_EQ(r.nees_steps, steps) << marg;
    }
    EXPECT_GT(nees, ChiSquareQuantile(0.005, dof)) << marg << ", dof " << dof;
    EXPECT_LT(nees, ChiSquareQuantile(0.995, dof)) << marg << ", dof " << dof;
    EXPECT_GT(pose_nees, 1.5) << marg;
    EXPECT_LT(pose_nees, 6.0) << marg;
  }
}

}  // namespace
}  // namespace splam
