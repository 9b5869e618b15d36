#include "planning/point_active_slam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <set>

#include "factors/angle.h"
#include "factors/chi_square.h"
#include "factors/range_bearing_factor.h"
#include "planning/active_slam_loop.h"
#include "planning/attractor.h"
#include "solvers/ekf.h"

namespace splam {
namespace {

ActiveSlamSetup TestSetup() {
  ActivePreset preset;
  EXPECT_TRUE(GetActivePreset("ch4-attractor", &preset).ok());
  return preset.planner_setup.slam;
}

// An EKF after a few noisy steps among features around the robot.
Ekf MakeEkf(const ActiveSlamSetup& setup, uint32_t seed) {
  EkfOptions o;
  o.motion_noise = setup.motion_noise;
  Ekf ekf(o);
  EXPECT_TRUE(ekf.Initialize(Eigen::Vector3d(0.1, -0.2, 0.3),
                             0.01 * Eigen::Matrix3d::Identity())
                  .ok());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<EkfObservation> obs;
  for (int j = 0; j < 6; ++j) {
    EkfObservation ob;
    ob.kind = EdgeKind::kRangeBearing;
    ob.z = Eigen::Vector2d(2.0 + 1.5 * u(rng), 0.7 * u(rng));
    ob.covariance = setup.sensor.Covariance();
    ob.landmark = 100 + j;
    obs.push_back(ob);
  }
  EXPECT_TRUE(ekf.Update(obs).ok());
  return ekf;
}

TEST(PointActiveSlamTest, PredictionEqualsEkfWithZeroInnovations) {
  const ActiveSlamSetup setup = TestSetup();
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    Ekf ekf = MakeEkf(setup, seed);
    SlamPrediction pred{ekf.mean(), ekf.covariance(), 0};
    const std::vector<UnicycleControl> controls = setup.Controls();
    int total_observed = 0;
    for (int step = 0; step < 4; ++step) {  // a D = 4 branch
      const UnicycleControl& u = controls[(seed + step) % controls.size()];
      const int m = PredictStepUnderAssumptions(setup, u, &pred);
      // The EKF with the same control (noise-free) and z = h(zeta^-).
      ASSERT_TRUE(ekf.Predict(u).ok());
      std::vector<EkfObservation> obs;
      for (LandmarkId id : ekf.FeatureIds()) {
        if (!setup.sensor.Sees(ekf.Pose(), ekf.Feature(id))) continue;
        EkfObservation ob;
        ob.kind = EdgeKind::kRangeBearing;
        ob.covariance = setup.sensor.Covariance();
        ob.landmark = id;
        Eigen::Matrix2d S;
        ASSERT_TRUE(ekf.Predicted(id, ob.kind, ob.covariance, &ob.z, &S).ok());
        obs.push_back(ob);
      }
      EXPECT_EQ(m, static_cast<int>(obs.size()));
      total_observed += m;
      if (!obs.empty()) {
        ASSERT_TRUE(ekf.Update(obs).ok());
      }
      ASSERT_EQ(pred.mean.size(), ekf.mean().size());
      EXPECT_LT((pred.mean - ekf.mean()).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((pred.covariance - ekf.covariance()).cwiseAbs().maxCoeff(),
                1e-12 * (1.0 + ekf.covariance().cwiseAbs().maxCoeff()))
          << "seed " << seed << " step " << step;
    }
    EXPECT_EQ(pred.observations, total_observed);
    EXPECT_GT(total_observed, 0) << "the branch must observe something";
  }
}

TEST(PointActiveSlamTest, ObservingReducesAndMovingBlindGrowsTrace) {
  ActiveSlamSetup setup = TestSetup();
  Ekf ekf = MakeEkf(setup, 3);
  SlamPrediction seen{ekf.mean(), ekf.covariance(), 0};
  SlamPrediction blind = seen;
  UnicycleControl u = setup.Controls()[2];
  PredictStepUnderAssumptions(setup, u, &seen);
  setup.sensor.max_range_m = 0.1;  // sees nothing
  PredictStepUnderAssumptions(setup, u, &blind);
  const double root = TracePerRow(ekf.covariance());
  EXPECT_GT(TracePerRow(blind.covariance), root);
  EXPECT_LT(TracePerRow(seen.covariance), TracePerRow(blind.covariance));
  EXPECT_EQ(blind.observations, 0);
}

// A belief of MakeEkf with its pose moved to `pose`.
Belief BeliefAt(const ActiveSlamSetup& setup, const Eigen::Vector3d& pose) {
  Ekf ekf = MakeEkf(setup, 2);
  Eigen::VectorXd mean = ekf.mean();
  mean.head<3>() = pose;
  return BeliefFromSlamState(mean, ekf.covariance());
}

TEST(PointActiveSlamTest, StopsAndTurnsWhenEveryBranchLeavesTheBox) {
  ActiveSlamSetup setup = TestSetup();
  setup.eets.horizon = 2;
  const double limit = setup.BoxLimit();
  // Feasible, 5 cm inside the limit, facing out (0.3 rad right of the
  // normal): every step of every branch (at most 6 deg of turn, 8 cm
  // forward) crosses it. The thesis' stop-and-turn turns left; the way-out
  // rule would turn right, the short way.
  const Eigen::Vector3d pose(limit - 0.05, 0.0, -0.3);
  ASSERT_TRUE(PositionFeasible(setup, PlanningConstraints(), pose.head<2>()));
  const Belief belief = BeliefAt(setup, pose);
  PointMpcPlanner mpc(setup);
  RandomControlPlanner random(setup);
  for (Planner* planner : std::vector<Planner*>{&mpc, &random}) {
    PlanResult plan;
    ASSERT_TRUE(planner->Plan(belief, PlanningConstraints(), &plan).ok());
    EXPECT_EQ(plan.summary.stop_reason, StopReason::kNoFeasibleControl)
        << planner->name();
    EXPECT_FALSE(plan.summary.escape) << planner->name();
    EXPECT_EQ(plan.controls[0](0), 0.0) << planner->name();
    EXPECT_EQ(plan.controls[0](1), setup.max_omega_radps) << planner->name();
  }
  // Facing into the box: MPC finds a feasible, searched control.
  PlanResult plan;
  const Belief inward = BeliefAt(setup, Eigen::Vector3d(limit - 0.05, 0, kPi));
  ASSERT_TRUE(mpc.Plan(inward, PlanningConstraints(), &plan).ok());
  EXPECT_NE(plan.summary.stop_reason, StopReason::kNoFeasibleControl);
  EXPECT_EQ(plan.controls[0](0), setup.speed_mps);
  // A pose that is not finite is bad input, not a stop-and-turn.
  Belief bad = BeliefAt(setup, pose);
  bad.agent_states[0](0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(mpc.Plan(bad, PlanningConstraints(), &plan).ok());
  EXPECT_FALSE(random.Plan(bad, PlanningConstraints(), &plan).ok());
}

TEST(PointActiveSlamTest, DrivesOutOfAZoneThatMovedOntoIt) {
  ActiveSlamSetup setup = TestSetup();
  setup.eets.horizon = 2;
  Ekf ekf = MakeEkf(setup, 2);
  const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
  const Eigen::Vector3d pose = ekf.Pose();
  // A zone of 1 m centred 0.2 m behind the robot: no 2-step branch leaves
  // it, and turning on the spot would never change that.
  PlanningConstraints constraints;
  const Eigen::Vector2d behind(-std::cos(pose(2)), -std::sin(pose(2)));
  constraints.no_go.push_back({pose.head<2>() + 0.2 * behind, 1.0});
  const double depth0 = PositionViolation(setup, constraints, pose.head<2>());
  EXPECT_NEAR(depth0, 0.8, 1e-12);
  PointMpcPlanner mpc(setup);
  RandomControlPlanner random(setup);
  for (Planner* planner : std::vector<Planner*>{&mpc, &random}) {
    PlanResult plan;
    ASSERT_TRUE(planner->Plan(belief, constraints, &plan).ok());
    EXPECT_EQ(plan.summary.stop_reason, StopReason::kNoFeasibleControl);
    EXPECT_TRUE(plan.summary.escape) << planner->name();
    // Straight ahead is straight out of the zone: the largest drop.
    EXPECT_EQ(plan.controls[0](0), setup.speed_mps) << planner->name();
    EXPECT_NEAR(plan.controls[0](1), 0.0, 1e-12) << planner->name();
  }
  bool escape = false;
  const UnicycleControl u = FallbackControl(setup, constraints, pose, &escape);
  EXPECT_TRUE(escape);
  const Eigen::Vector3d next =
      UnicycleStep<double>(pose, u.v_mps, u.omega_radps, u.dt_s);
  EXPECT_NEAR(PositionViolation(setup, constraints, next.head<2>()),
              depth0 - setup.speed_mps * setup.dt_s, 1e-9);
}

// Applies FallbackControl until `pose` is feasible (noise-free motion, at
// most `max_steps`); returns the steps taken and counts the turns on the
// spot. The summed violation never grows.
int ReturnSteps(const ActiveSlamSetup& setup, const PlanningConstraints& c,
                Eigen::Vector3d pose, int max_steps, int* turns_in_place) {
  double violation = PositionViolation(setup, c, pose.head<2>());
  int steps = 0;
  *turns_in_place = 0;
  while (!PositionFeasible(setup, c, pose.head<2>()) && steps < max_steps) {
    const UnicycleControl u = FallbackControl(setup, c, pose);
    *turns_in_place += u.v_mps == 0.0;
    pose = UnicycleStep<double>(pose, u.v_mps, u.omega_radps, u.dt_s);
    const double next = PositionViolation(setup, c, pose.head<2>());
    EXPECT_LE(next, violation + 1e-12) << "step " << steps;
    violation = next;
    ++steps;
  }
  return steps;
}

// From any heading outside the box, the fallback brings the robot back in:
// it turns the short way (at most a quarter turn, until a step leads in),
// then drives. Without it the robot turned on the spot for the rest of the
// run.
TEST(PointActiveSlamTest, FallbackReturnsAnEstimateThatLeftTheBox) {
  const ActiveSlamSetup setup = TestSetup();
  const PlanningConstraints none;
  const double limit = setup.BoxLimit();
  const double step_m = setup.speed_mps * setup.dt_s;
  const double turn_rad = setup.max_omega_radps * setup.dt_s;
  const int quarter_turn = static_cast<int>(std::ceil(kPi / 2 / turn_rad)) + 1;
  for (int k = -8; k < 8; ++k) {
    const double heading = k * kPi / 8;
    for (const Eigen::Vector2d& p :
         {Eigen::Vector2d(limit + 2.0, 0.3), Eigen::Vector2d(-limit - 1.0, 4.0),
          Eigen::Vector2d(limit + 0.5, -limit - 0.5)}) {
      const double depth = PositionViolation(setup, none, p);
      ASSERT_GT(depth, 0.0);
      // The turn, then up to twice the straight-line distance (the turn
      // ends in an arc).
      const int bound =
          quarter_turn + static_cast<int>(std::ceil(2.0 * depth / step_m));
      int turns = 0;
      const int steps = ReturnSteps(
          setup, none, Eigen::Vector3d(p(0), p(1), heading), bound + 1, &turns);
      EXPECT_LE(steps, bound)
          << "heading " << heading << " from " << p.transpose();
      EXPECT_LE(turns, quarter_turn)
          << "heading " << heading << " from " << p.transpose();
    }
  }
}

// Three overlapping no-go discs around the robot (estimated features close
// together), and a disc across the box limit: every step deepens one disc,
// but the summed violation falls, and the robot gets out.
TEST(PointActiveSlamTest, FallbackLeavesOverlappingZones) {
  const ActiveSlamSetup setup = TestSetup();
  PlanningConstraints three;
  for (int k = 0; k < 3; ++k) {
    const double a = 2.0 * kPi * k / 3.0;
    three.no_go.push_back(
        {Eigen::Vector2d(0.2 * std::cos(a), 0.2 * std::sin(a)), 0.3});
  }
  PlanningConstraints edge;
  const double limit = setup.BoxLimit();
  edge.no_go.push_back({Eigen::Vector2d(limit, 0.0), 0.3});
  edge.no_go.push_back({Eigen::Vector2d(limit - 0.2, 0.15), 0.3});
  for (int k = -8; k < 8; ++k) {
    const double heading = k * kPi / 8;
    int turns = 0;
    EXPECT_LE(
        ReturnSteps(setup, three, Eigen::Vector3d(0, 0, heading), 60, &turns),
        40)
        << "three discs, heading " << heading;
    EXPECT_LE(
        ReturnSteps(setup, edge, Eigen::Vector3d(limit + 0.05, 0.05, heading),
                    60, &turns),
        40)
        << "disc across the box limit, heading " << heading;
  }
}

TEST(PointActiveSlamTest, MpcPicksTheBranchWithTheSmallestPredictedTrace) {
  ActiveSlamSetup setup = TestSetup();
  setup.eets.horizon = 2;
  setup.eets.max_doublings = 0;
  Ekf ekf = MakeEkf(setup, 4);
  const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
  PointMpcPlanner mpc(setup);
  PlanResult plan;
  ASSERT_TRUE(mpc.Plan(belief, PlanningConstraints(), &plan).ok());
  // Brute force over the 25 branches.
  const std::vector<UnicycleControl> c = setup.Controls();
  double best = std::numeric_limits<double>::infinity();
  int best_first = -1;
  for (size_t a = 0; a < c.size(); ++a) {
    for (size_t b = 0; b < c.size(); ++b) {
      SlamPrediction p{ekf.mean(), ekf.covariance(), 0};
      PredictStepUnderAssumptions(setup, c[a], &p);
      PredictStepUnderAssumptions(setup, c[b], &p);
      if (TracePerRow(p.covariance) < best) {
        best = TracePerRow(p.covariance);
        best_first = static_cast<int>(a);
      }
    }
  }
  EXPECT_NEAR(-plan.summary.best_value, best, 1e-15);
  EXPECT_EQ(plan.controls[0](1), c[best_first].omega_radps);
}

TEST(PointActiveSlamTest, BadBeliefIsAnError) {
  const ActiveSlamSetup setup = TestSetup();
  PointMpcPlanner mpc(setup);
  Belief belief;
  belief.agent_states.push_back(Eigen::Vector3d::Zero());
  belief.joint_covariance = Eigen::MatrixXd::Identity(4, 4);
  PlanResult plan;
  plan.controls = {Eigen::Vector2d(7, 7)};
  EXPECT_FALSE(mpc.Plan(belief, PlanningConstraints(), &plan).ok());
  EXPECT_EQ(plan.controls[0](0), 7.0);  // untouched
}

// A covariance that is one rigid motion of the map is all rigid; independent
// isotropic feature errors are rigid only in the 3 of their 2J dimensions
// the motion spans (G S G^T is then sigma^2 times a rank-3 projection).
TEST(PointActiveSlamTest, RigidMapUncertaintySeparatesTheRigidPart) {
  const int J = 5;
  Eigen::VectorXd mean(3 + 2 * J);
  mean << 0.3, -0.2, 0.1, 1.0, 2.0, -3.0, 1.0, 4.0, -2.0, 0.5, 6.0, -1.0, -4.0;
  Eigen::MatrixXd G(2 * J, 3);
  for (int i = 0; i < J; ++i) {
    G.row(2 * i) << 1.0, 0.0, -mean(4 + 2 * i);
    G.row(2 * i + 1) << 0.0, 1.0, mean(3 + 2 * i);
  }
  Eigen::Matrix3d S;
  S << 0.004, 0.001, 0.0002, 0.001, 0.002, -0.0001, 0.0002, -0.0001, 0.0003;
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(3 + 2 * J, 3 + 2 * J);
  P.bottomRightCorner(2 * J, 2 * J) = G * S * G.transpose();
  RigidMapUncertainty r;
  ASSERT_TRUE(ComputeRigidMapUncertainty(mean, P, &r).ok());
  EXPECT_NEAR(r.fraction, 1.0, 1e-9);
  EXPECT_NEAR(r.sigma_x_m, std::sqrt(0.004), 1e-9);
  EXPECT_NEAR(r.sigma_y_m, std::sqrt(0.002), 1e-9);
  EXPECT_NEAR(r.sigma_theta_rad, std::sqrt(0.0003), 1e-9);
  P.bottomRightCorner(2 * J, 2 * J) =
      0.01 * Eigen::MatrixXd::Identity(2 * J, 2 * J);
  ASSERT_TRUE(ComputeRigidMapUncertainty(mean, P, &r).ok());
  EXPECT_NEAR(r.fraction, 3.0 / (2.0 * J), 1e-9);
  // Bad input.
  EXPECT_FALSE(ComputeRigidMapUncertainty(mean.head(5), P, &r).ok());
  EXPECT_FALSE(
      ComputeRigidMapUncertainty(mean, P.topLeftCorner(5, 5), &r).ok());
  Eigen::VectorXd nan = mean;
  nan(4) = std::nan("");
  EXPECT_FALSE(ComputeRigidMapUncertainty(nan, P, &r).ok());
  Eigen::VectorXd one_point = mean;
  for (int i = 0; i < J; ++i) one_point.segment<2>(3 + 2 * i) << 1.0, 1.0;
  const Status s = ComputeRigidMapUncertainty(one_point, P, &r);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("do not fix a rotation"), std::string::npos)
      << s.message();
}

// Three features seen once from an exactly known start: each bearing has
// sigma_b, so their mean bearing has sigma_b / sqrt(3); a far feature that is
// not a start feature only adds its r^2 to what the rotation costs.
TEST(PointActiveSlamTest, StartRotationOfTheFirstFeatures) {
  const double sb = 0.0174533, r = 3.0;
  Eigen::VectorXd mean(11);
  mean << 0.0, 0.0, 0.0, r, 0.0, 0.0, r, -r, 0.0, 10.0, 0.0;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(11, 11);
  // Radial 0.04, across the line of sight (r sigma_b)^2.
  P(3, 3) = 0.04;
  P(4, 4) = r * r * sb * sb;
  P(5, 5) = r * r * sb * sb;
  P(6, 6) = 0.04;
  P(7, 7) = 0.04;
  P(8, 8) = r * r * sb * sb;
  StartRotation out;
  const Eigen::Vector2d start = Eigen::Vector2d::Zero();
  ASSERT_TRUE(ComputeStartRotation(mean, P, start, {0, 1, 2}, &out).ok());
  EXPECT_NEAR(out.sigma_theta_rad, sb / std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(out.trace_per_row, sb * sb / 3.0 * (3 * r * r + 100.0) / 11.0,
              1e-15);
  // Block-diagonal P: knowing the start features exactly leaves only the
  // far feature (rows 9, 10, both 0 here) and the pose (0): nothing.
  EXPECT_NEAR(out.conditional_trace_per_row, 0.0, 1e-15);
  ASSERT_TRUE(ComputeStartRotation(mean, P, start, {0}, &out).ok());
  EXPECT_NEAR(out.conditional_trace_per_row,
              (P.trace() - P(3, 3) - P(4, 4)) / 11.0, 1e-15);

  // A dense P: the conditional covariance of the other rows is also the
  // inverse of their block of the information matrix.
  {
    std::mt19937 rng(7);
    std::normal_distribution<double> nd(0.0, 1.0);
    Eigen::MatrixXd A(11, 11);
    for (int i = 0; i < 11; ++i) {
      for (int j = 0; j < 11; ++j) A(i, j) = 0.1 * nd(rng);
    }
    const Eigen::MatrixXd D =
        A * A.transpose() + 1e-3 * Eigen::MatrixXd::Identity(11, 11);
    ASSERT_TRUE(ComputeStartRotation(mean, D, start, {2, 0}, &out).ok());
    const Eigen::MatrixXd info = D.inverse();
    const std::vector<int> rest = {0, 1, 2, 5, 6, 9, 10};  // not 0, 2
    Eigen::MatrixXd info_rr(rest.size(), rest.size());
    for (size_t i = 0; i < rest.size(); ++i) {
      for (size_t j = 0; j < rest.size(); ++j) {
        info_rr(i, j) = info(rest[i], rest[j]);
      }
    }
    EXPECT_NEAR(out.conditional_trace_per_row, info_rr.inverse().trace() / 11.0,
                1e-12);
    EXPECT_LT(out.conditional_trace_per_row, D.trace() / 11.0);
  }

  // A covariance that is one rotation about the start (sigma 0.01) of the
  // pose and every feature: the start features' rotation is that sigma, and
  // the trace it leaves is the features' whole trace.
  Eigen::VectorXd g = Eigen::VectorXd::Zero(11);
  g(2) = 1.0;  // the heading turns with the map; the pose sits at the start
  for (int j = 0; j < 4; ++j) {
    g.segment<2>(3 + 2 * j) << -mean(4 + 2 * j), mean(3 + 2 * j);
  }
  const Eigen::MatrixXd R = 1e-4 * g * g.transpose();
  ASSERT_TRUE(ComputeStartRotation(mean, R, start, {0, 1}, &out).ok());
  EXPECT_NEAR(out.sigma_theta_rad, 0.01, 1e-12);
  EXPECT_NEAR(out.trace_per_row, (R.trace() - 1e-4) / 11.0, 1e-15);
  // A rank-one P has no positive-definite start block: not defined.
  EXPECT_EQ(out.conditional_trace_per_row, -1.0);

  // Bad input names what is wrong.
  auto message = [&](const Eigen::VectorXd& m, const Eigen::MatrixXd& c,
                     const std::vector<int>& f) {
    const Status s = ComputeStartRotation(m, c, start, f, &out);
    return s.ok() ? std::string("ok") : s.message();
  };
  EXPECT_NE(message(mean, P, {}).find("no features seen from the start"),
            std::string::npos);
  EXPECT_NE(message(mean, P, {4}).find("feature index 4 is not in the state"),
            std::string::npos);
  EXPECT_NE(message(mean.head(10), P, {0}).find("matching covariance"),
            std::string::npos);
  Eigen::VectorXd at_start = mean;
  at_start.segment<2>(3).setZero();
  EXPECT_NE(message(at_start, P, {0}).find("sits at the start"),
            std::string::npos);
  EXPECT_NE(message(mean, P, {-1}).find("feature index -1 is not in the state"),
            std::string::npos);
  EXPECT_NE(message(mean, P, {1, 0, 1}).find("feature index 1 is listed twice"),
            std::string::npos);
  EXPECT_NE(
      message(mean, P.topLeftCorner(9, 9), {0}).find("matching covariance"),
      std::string::npos);
  Eigen::MatrixXd nan = P;
  nan(5, 5) = std::nan("");
  EXPECT_NE(message(mean, nan, {0}).find("non-finite mean or covariance"),
            std::string::npos);
  const Eigen::Vector2d bad_start(std::nan(""), 0.0);
  const Status s = ComputeStartRotation(mean, P, bad_start, {0}, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite start position"), std::string::npos);
  EXPECT_FALSE(ComputeStartRotation(mean, P, start, {0}, nullptr).ok());
}

TEST(AttractorTest, DisabledAttractorPlansExactlyLikePlainMpc) {
  const ActiveSlamSetup setup = TestSetup();
  AttractorOptions off;
  off.enabled = false;
  AttractorMpcPlanner with_off(setup, off);
  PointMpcPlanner mpc(setup);
  for (uint32_t seed = 1; seed <= 8; ++seed) {
    Ekf ekf = MakeEkf(setup, seed);
    const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
    PlanningConstraints constraints;
    for (const auto& f : belief.feature_means) {
      constraints.no_go.push_back({f, 0.3});
    }
    PlanResult a, b;
    ASSERT_TRUE(with_off.Plan(belief, constraints, &a).ok());
    ASSERT_TRUE(mpc.Plan(belief, constraints, &b).ok());
    EXPECT_EQ(a.controls[0], b.controls[0]);
    ASSERT_EQ(a.sequence.size(), b.sequence.size());
    for (size_t k = 0; k < a.sequence.size(); ++k) {
      EXPECT_EQ(a.sequence[k][0], b.sequence[k][0]);
    }
    EXPECT_EQ(a.summary.best_value, b.summary.best_value);
    EXPECT_EQ(a.summary.stop_reason, b.summary.stop_reason);
    EXPECT_FALSE(with_off.has_attractor());
  }
  // Enabled, it plans on a different (artificial) state.
  AttractorOptions on;
  on.anchor_steps = 0;
  AttractorMpcPlanner with_on(setup, on);
  Ekf ekf = MakeEkf(setup, 1);
  const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
  PlanResult a;
  ASSERT_TRUE(with_on.Plan(belief, PlanningConstraints(), &a).ok());
  EXPECT_TRUE(with_on.has_attractor());
}

// The anchor phase: the first anchor_steps plans are exactly plain MPC's,
// with no attractor and the mode machine not started; the next one uses the
// attractor.
TEST(AttractorTest, AnchorPhaseIsPlainMpc) {
  const ActiveSlamSetup setup = TestSetup();
  AttractorOptions o;
  o.anchor_steps = 3;
  AttractorMpcPlanner planner(setup, o);
  PointMpcPlanner mpc(setup);
  Ekf ekf = MakeEkf(setup, 2);
  const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
  for (int step = 0; step < 3; ++step) {
    PlanResult a, b;
    ASSERT_TRUE(planner.Plan(belief, PlanningConstraints(), &a).ok());
    ASSERT_TRUE(mpc.Plan(belief, PlanningConstraints(), &b).ok());
    EXPECT_EQ(a.controls[0], b.controls[0]) << step;
    EXPECT_EQ(a.summary.best_value, b.summary.best_value) << step;
    EXPECT_FALSE(planner.has_attractor()) << step;
    EXPECT_TRUE(planner.machine().transitions().empty()) << step;
  }
  PlanResult a;
  ASSERT_TRUE(planner.Plan(belief, PlanningConstraints(), &a).ok());
  EXPECT_TRUE(planner.has_attractor());
  ASSERT_FALSE(planner.machine().transitions().empty());
  EXPECT_EQ(planner.machine().transitions()[0].step, 3);
  AttractorOptions bad;
  bad.anchor_steps = -1;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("anchor steps"), std::string::npos) << error;
}

TEST(AttractorTest, ExploreAugmentsImproveMovesTheFeature) {
  const ActiveSlamSetup setup = TestSetup();
  Ekf ekf = MakeEkf(setup, 5);
  const SlamPrediction real{ekf.mean(), ekf.covariance(), 0};
  const SlamPrediction copy = real;
  const Eigen::Vector2d at =
      PlaceAttractor(real.mean.head<3>(), Eigen::Vector2d(8.0, 8.0), 5.0);
  EXPECT_NEAR((at - real.mean.head<2>()).norm(), 5.0, 1e-12);
  SlamPrediction art;
  ASSERT_TRUE(BuildArtificialState(real, ActiveMode::kExplore, at, -1,
                                   setup.sensor, &art)
                  .ok());
  const int n = static_cast<int>(real.mean.size());
  ASSERT_EQ(art.mean.size(), n + 2);
  EXPECT_EQ(art.mean.head(n), real.mean);
  EXPECT_EQ(art.mean.tail<2>(), at);
  EXPECT_EQ(art.covariance.topLeftCorner(n, n), real.covariance);
  EXPECT_EQ(art.covariance.topRightCorner(n, 2).cwiseAbs().maxCoeff(), 0.0);
  // P_new against numeric Jacobians of RangeBearingToWorld.
  const Eigen::Vector3d pose = real.mean.head<3>();
  const Eigen::Vector2d d = at - pose.head<2>();
  const Eigen::Vector2d z(d.norm(), std::atan2(d(1), d(0)) - pose(2));
  auto g = [](const Eigen::Vector3d& x, const Eigen::Vector2d& zz) {
    return RangeBearingToWorld<double>(x, zz(0), zz(1));
  };
  Eigen::Matrix<double, 2, 3> Gx;
  Eigen::Matrix2d Gz;
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e(i) = h;
    Gx.col(i) = (g(pose + e, z) - g(pose - e, z)) / (2 * h);
  }
  for (int i = 0; i < 2; ++i) {
    Eigen::Vector2d e = Eigen::Vector2d::Zero();
    e(i) = h;
    Gz.col(i) = (g(pose, z + e) - g(pose, z - e)) / (2 * h);
  }
  const Eigen::Matrix2d expected =
      Gx * real.covariance.topLeftCorner<3, 3>() * Gx.transpose() +
      Gz * setup.sensor.Covariance() * Gz.transpose();
  EXPECT_LT((art.covariance.bottomRightCorner<2, 2>() - expected)
                .cwiseAbs()
                .maxCoeff(),
            1e-7);
  // Eq. 4.20.
  ASSERT_TRUE(BuildArtificialState(real, ActiveMode::kImproveMap, at, 2,
                                   setup.sensor, &art)
                  .ok());
  EXPECT_EQ(art.covariance, real.covariance);
  EXPECT_EQ(art.mean.segment<2>(3 + 4), at);
  EXPECT_EQ(art.mean.head(7), real.mean.head(7));
  EXPECT_FALSE(BuildArtificialState(real, ActiveMode::kImproveMap, at, 99,
                                    setup.sensor, &art)
                   .ok());
  EXPECT_EQ(real.mean, copy.mean);  // the input is never modified
  EXPECT_EQ(real.covariance, copy.covariance);
}

// keep_reachable (thesis L1130): a reference behind the robot puts the
// attractor at the edge of the cone (the planner uses the field of view), on
// the reference's side; a reference inside the cone is left on its line.
TEST(AttractorTest, ReachablePlacementClampsTheBearing) {
  const Eigen::Vector3d pose(1.0, -2.0, 0.3);
  const double reach = 0.9;
  auto bearing = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d d = p - pose.head<2>();
    return WrapAngle(std::atan2(d(1), d(0)) - pose(2));
  };
  // Inside the cone: identical to PlaceAttractor.
  const Eigen::Vector2d ahead = pose.head<2>() + Eigen::Vector2d(3.0, 1.5);
  EXPECT_EQ(PlaceReachableAttractor(pose, ahead, 4.0, reach),
            PlaceAttractor(pose, ahead, 4.0));
  // Behind and to the left / to the right: clamped to +-reach.
  for (double side : {1.0, -1.0}) {
    const double a = pose(2) + side * 2.5;
    const Eigen::Vector2d behind =
        pose.head<2>() + 6.0 * Eigen::Vector2d(std::cos(a), std::sin(a));
    const Eigen::Vector2d at =
        PlaceReachableAttractor(pose, behind, 4.0, reach);
    EXPECT_NEAR((at - pose.head<2>()).norm(), 4.0, 1e-12);
    EXPECT_NEAR(bearing(at), side * reach, 1e-12);
  }
  // No limit (reach >= pi) and a reference on the robot.
  const Eigen::Vector2d back = pose.head<2>() - Eigen::Vector2d(3.0, 0.5);
  EXPECT_EQ(PlaceReachableAttractor(pose, back, 4.0, kPi),
            PlaceAttractor(pose, back, 4.0));
  EXPECT_EQ(PlaceReachableAttractor(pose, pose.head<2>(), 4.0, reach),
            Eigen::Vector2d(pose.head<2>()));
}

// In the planner: with keep_reachable the attractor lies inside the field of
// view, at range - D v dt; with the literal placement it is at sensor range.
TEST(AttractorTest, PlannerKeepsTheAttractorReachable) {
  ActivePreset preset;
  ASSERT_TRUE(GetActivePreset("ch4-attractor", &preset).ok());
  const ActiveSlamSetup& slam = preset.planner_setup.slam;
  const double horizon_s = slam.eets.horizon * slam.dt_s;
  const double reach = slam.sensor.fov_half_angle_rad;
  const double range = slam.sensor.max_range_m - slam.speed_mps * horizon_s;
  for (bool keep : {true, false}) {
    AttractorOptions options = preset.planner_setup.attractor;
    options.keep_reachable = keep;
    options.anchor_steps = 0;  // the attractor from the first plan
    AttractorMpcPlanner planner(slam, options);
    Ekf ekf = MakeEkf(slam, 3);
    const Belief belief = BeliefFromSlamState(ekf.mean(), ekf.covariance());
    PlanResult r;
    ASSERT_TRUE(planner.Plan(belief, PlanningConstraints(), &r).ok());
    ASSERT_TRUE(planner.has_attractor());
    const Eigen::Vector3d pose = ekf.mean().head<3>();
    const Eigen::Vector2d d = planner.attractor() - pose.head<2>();
    const double b = std::abs(WrapAngle(std::atan2(d(1), d(0)) - pose(2)));
    if (keep) {
      EXPECT_LE(b, reach + 1e-9);
      EXPECT_NEAR(d.norm(), range, 1e-9);
    } else {
      EXPECT_NEAR(d.norm(), slam.sensor.max_range_m, 1e-9);
    }
  }
}

// explored_margin_sigma: the planner's grid forgets a point only when it is
// within range minus the margin; RemoveExplored's margin shortens the range
// for both rules (range, and range + field of view).
TEST(AttractorTest, ExploredMarginShortensTheRange) {
  PointSensor sensor;
  sensor.max_range_m = 5.0;
  sensor.fov_half_angle_rad = kPi / 4.0;
  for (bool fov : {false, true}) {
    AttractorOptions options;
    options.explored_needs_fov = fov;
    // The nearest cell centre ahead on the x axis from (-1.25, -1.25) at
    // heading 0 is (3.75, -1.25): just inside 5 m.
    const Eigen::Vector3d pose(-1.25 + 1e-9, -1.25, 0.0);
    ExplorationGrid a(10.0, 2.5), b(10.0, 2.5);
    RemoveExplored(options, sensor, pose, &a, 0.0);
    RemoveExplored(options, sensor, pose, &b, 0.5);
    auto has = [](const ExplorationGrid& g, const Eigen::Vector2d& p) {
      for (const Eigen::Vector2d& q : g.remaining()) {
        if ((q - p).norm() < 1e-9) return true;
      }
      return false;
    };
    const Eigen::Vector2d edge(3.75, -1.25);
    EXPECT_FALSE(has(a, edge)) << "fov " << fov;
    EXPECT_TRUE(has(b, edge)) << "fov " << fov;
    EXPECT_GT(b.remaining().size(), a.remaining().size());
    for (const Eigen::Vector2d& q : a.remaining()) {
      if (!has(b, q)) ADD_FAILURE() << "margin removed more than none";
    }
  }
  AttractorOptions bad;
  bad.explored_margin_sigma = -1.0;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("margin"), std::string::npos) << error;
}

TEST(AttractorTest, AttractorNeverEntersTheEkfState) {
  ActivePreset preset;
  ASSERT_TRUE(GetActivePreset("ch4-attractor", &preset).ok());
  ActiveWorld world;
  ASSERT_TRUE(MakeActiveWorld(preset, 3, &world).ok());
  ActiveRunOptions options;
  options.setup = preset.planner_setup;
  options.planner = "mpc+attractor";
  options.steps = 300;
  options.seed = 3;
  int with_attractor = 0;
  ActiveRunResult result;
  ASSERT_TRUE(RunActiveSlam(world, options, &result,
                            [&](int dim, const ActiveStepRecord& rec) {
                              EXPECT_EQ(dim, 3 + 2 * rec.features);
                              with_attractor += rec.has_attractor;
                            })
                  .ok());
  EXPECT_GT(with_attractor, 250);
  // Every EKF feature is a real landmark, seen by the real sensor.
  ASSERT_EQ(static_cast<int>(result.feature_ids.size()), result.features_found);
  EXPECT_EQ(result.mean.size(), 3 + 2 * result.features_found);
  for (LandmarkId id : result.feature_ids) {
    EXPECT_EQ(world.landmarks.count(id), 1u) << id;
  }
  EXPECT_FALSE(result.transitions.empty());
}

TEST(ActiveLoopTest, PresetsAndWorlds) {
  ActivePreset p;
  EXPECT_FALSE(GetActivePreset("ch9", &p).ok());
  ASSERT_TRUE(GetActivePreset("ch4-noise", &p).ok());
  EXPECT_EQ(p.noise_levels.size(), 4u);
  EXPECT_EQ(p.planner_setup.slam.num_options, 3);
  ASSERT_TRUE(GetActivePreset("ch4-attractor", &p).ok());
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    ActiveWorld w;
    ASSERT_TRUE(MakeActiveWorld(p, seed, &w).ok());
    EXPECT_EQ(w.landmarks.size(), 22u);
    int visible = 0;
    for (const auto& [id, l] : w.landmarks) {
      visible += p.planner_setup.slam.sensor.Sees(w.start, l);
    }
    EXPECT_EQ(visible, 3);
  }
}

TEST(ActiveLoopTest, StateNeesMatchesFeaturesByIdAndWrapsTheHeading) {
  const std::map<LandmarkId, Eigen::Vector2d> world = {
      {7, Eigen::Vector2d(1.0, 2.0)}, {3, Eigen::Vector2d(-4.0, 0.5)}};
  const Eigen::Vector3d truth(0.5, -0.5, -kPi + 0.01);
  // The belief holds feature 3 before feature 7; the heading estimate is on
  // the other side of +-pi, 0.02 rad from the truth.
  Eigen::VectorXd mean(7);
  mean << 0.6, -0.5, kPi - 0.01, -4.0, 0.2, 1.5, 2.0;
  const Eigen::VectorXd sigma =
      (Eigen::VectorXd(7) << 0.1, 0.2, 0.01, 0.3, 0.3, 0.5, 0.5).finished();
  const Eigen::MatrixXd P = sigma.array().square().matrix().asDiagonal();
  double nees = 0.0;
  ASSERT_TRUE(StateNees(mean, P, {3, 7}, truth, world, &nees).ok());
  // (0.1/0.1)^2 + 0 + (-0.02/0.01)^2 + 0 + (-0.3/0.3)^2 + (0.5/0.5)^2 + 0.
  EXPECT_NEAR(nees, 1.0 + 4.0 + 1.0 + 1.0, 1e-9);
  // The error itself, the same matching and wrap.
  Eigen::VectorXd error;
  ASSERT_TRUE(StateError(mean, {3, 7}, truth, world, &error).ok());
  const Eigen::VectorXd expected =
      (Eigen::VectorXd(7) << 0.1, 0.0, -0.02, 0.0, -0.3, 0.5, 0.0).finished();
  EXPECT_LT((error - expected).cwiseAbs().maxCoeff(), 1e-12) << error;
  EXPECT_FALSE(StateError(mean, {3, 7}, truth, world, nullptr).ok());
  const Eigen::VectorXd kept = error;
  const Status bad_id = StateError(mean, {8, 7}, truth, world, &error);
  ASSERT_FALSE(bad_id.ok());
  EXPECT_NE(bad_id.message().find("feature id 8"), std::string::npos);
  EXPECT_EQ(error, kept);

  // Bad input is an error naming what is wrong; the output is untouched.
  nees = -7.0;
  Status s = StateNees(mean, P, {3, 8}, truth, world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("feature id 8"), std::string::npos) << s.message();
  s = StateNees(mean, P, {3}, truth, world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("1 feature ids"), std::string::npos)
      << s.message();
  Eigen::VectorXd nan_mean = mean;
  nan_mean(5) = std::nan("");
  s = StateNees(nan_mean, P, {3, 7}, truth, world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite mean"), std::string::npos);
  std::map<LandmarkId, Eigen::Vector2d> nan_world = world;
  nan_world[7].x() = std::nan("");
  s = StateNees(mean, P, {3, 7}, truth, nan_world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("true position of feature 7"), std::string::npos)
      << s.message();
  EXPECT_FALSE(StateNees(mean, P, {3, 7}, truth, world, nullptr).ok());
  Eigen::MatrixXd nan_P = P;
  nan_P(2, 3) = std::nan("");
  s = StateNees(mean, nan_P, {3, 7}, truth, world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite covariance"), std::string::npos);
  s = StateNees(mean, P.topLeftCorner(5, 5), {3, 7}, truth, world, &nees);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("covariance 5x5"), std::string::npos)
      << s.message();
  EXPECT_EQ(nees, -7.0);
  // A covariance that is not positive definite has no NEES: -1, as the pose's.
  Eigen::MatrixXd not_pd = P;
  not_pd(4, 4) = -0.1;
  ASSERT_TRUE(StateNees(mean, not_pd, {3, 7}, truth, world, &nees).ok());
  EXPECT_EQ(nees, -1.0);
}

// The EKF in the closed loop (MPC(3) + attractor, ch4-attractor): the final
// pose-and-map NEES summed over 12 seeded trials of 400 steps is chi2 with
// the summed dof when the final covariance (and so trace(P_T)/rows) is
// honest; it must lie inside the two-sided 99 % band.
TEST(ActiveLoopTest, EkfFinalBeliefIsConsistentInTheLoop) {
  ActivePreset preset;
  ASSERT_TRUE(GetActivePreset("ch4-attractor", &preset).ok());
  double nees = 0.0;
  int dof = 0;
  // e^T e = sum_i lambda_i chi2_1 if e ~ N(0, P): mean trace(P), variance
  // 2 trace(P^2). Its sum over the trials is matched to c chi2_nu with
  // c = sum trace(P^2) / sum trace(P) and nu = (sum trace(P))^2 /
  // sum trace(P^2) (one eigen-direction carries most of each trace, so a
  // normal approximation would be poor).
  double sq_error = 0.0, trace = 0.0, trace_sq = 0.0;
  for (uint32_t seed = 200; seed < 212; ++seed) {
    ActiveWorld world;
    ASSERT_TRUE(MakeActiveWorld(preset, seed, &world).ok());
    ActiveRunOptions o;
    o.setup = preset.planner_setup;
    o.planner = "mpc+attractor";
    o.steps = 400;
    o.seed = seed;
    ActiveRunResult r;
    ASSERT_TRUE(RunActiveSlam(world, o, &r).ok()) << seed;
    ASSERT_EQ(r.final_nees_dof, static_cast<int>(r.mean.size())) << seed;
    double check = 0.0;
    ASSERT_TRUE(StateNees(r.mean, r.covariance, r.feature_ids,
                          r.records.back().true_pose, world.landmarks, &check)
                    .ok());
    EXPECT_DOUBLE_EQ(r.final_nees, check) << seed;
    nees += r.final_nees;
    dof += r.final_nees_dof;
    Eigen::VectorXd error;
    ASSERT_TRUE(StateError(r.mean, r.feature_ids, r.records.back().true_pose,
                           world.landmarks, &error)
                    .ok());
    EXPECT_DOUBLE_EQ(r.final_sq_error_per_row,
                     error.squaredNorm() / error.size())
        << seed;
    sq_error += error.squaredNorm();
    trace += r.covariance.trace();
    trace_sq += r.covariance.squaredNorm();  // trace(P^2), P symmetric
  }
  EXPECT_GT(nees, ChiSquareQuantile(0.005, dof)) << "dof " << dof;
  EXPECT_LT(nees, ChiSquareQuantile(0.995, dof)) << "dof " << dof;
  // The squared error the final trace predicts, two-sided 99 %.
  const double c = trace_sq / trace, nu = trace * trace / trace_sq;
  EXPECT_GT(sq_error / c, ChiSquareQuantile(0.005, nu))
      << "sum e^T e " << sq_error << ", sum trace(P) " << trace << ", nu "
      << nu;
  EXPECT_LT(sq_error / c, ChiSquareQuantile(0.995, nu))
      << "sum e^T e " << sq_error << ", sum trace(P) " << trace << ", nu "
      << nu;
}

// 4.4's +-pi/8 view with no range limit (ch4-noise, level 1, MPC(1)): the
// EKF drifts, and in several of these 10 trials its estimate left the box.
// Before FallbackControl the robot then turned on the spot until the
// estimate came back: 3 trials for their last 608-764 of 1000 steps.
TEST(ActiveLoopTest, AnEstimateOutsideTheBoxDoesNotFreezeTheRobot) {
  ActivePreset preset;
  ASSERT_TRUE(GetActivePreset("ch4-noise", &preset).ok());
  preset.planner_setup.slam.sensor.fov_half_angle_rad = kPi / 8.0;
  ActivePlannerSetup setup = preset.planner_setup;
  setup.slam.motion_noise.sigma_v_mps = preset.noise_levels[1](0);
  setup.slam.motion_noise.sigma_omega_radps = preset.noise_levels[1](1);
  setup.slam.eets.horizon = 1;
  const int full_turn = static_cast<int>(
      std::ceil(2.0 * kPi / (setup.slam.max_omega_radps * setup.slam.dt_s)));
  int escapes = 0;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    ActiveWorld world;
    ASSERT_TRUE(MakeActiveWorld(preset, seed, &world).ok());
    ActiveRunOptions o;
    o.setup = setup;
    o.setup.slam.seed = seed;
    o.planner = "mpc";
    o.steps = 1000;
    o.seed = seed;
    ActiveRunResult r;
    ASSERT_TRUE(RunActiveSlam(world, o, &r).ok()) << seed;
    int run = 0, longest = 0, any_run = 0, longest_any = 0;
    int escape_records = 0;
    for (const ActiveStepRecord& rec : r.records) {
      const bool escape = rec.stop_reason == "escape";
      run = rec.stop_reason == "no_feasible_control" ? run + 1 : 0;
      any_run = escape || run > 0 ? any_run + 1 : 0;
      longest = std::max(longest, run);
      longest_any = std::max(longest_any, any_run);
      escape_records += escape;
    }
    // Stop-and-turns in a row: a whole turn passes every heading; the
    // estimate moves while turning (odometry noise, updates), so allow two.
    EXPECT_LE(longest, 2 * full_turn) << "seed " << seed;
    // Nor do escapes and stop-and-turns hand the robot back and forth.
    EXPECT_LE(longest_any, 3 * full_turn) << "seed " << seed;
    std::cout << "seed " << seed << ": longest stop-and-turn run " << longest
              << ", with escapes " << longest_any << "\n";
    EXPECT_EQ(escape_records, r.escape_moves) << "seed " << seed;
    escapes += r.escape_moves;
  }
  EXPECT_GT(escapes, 0);  // the runs do exercise the fallback
}

TEST(ActiveLoopTest, BaselinesRunAndUnknownPlannerIsAnError) {
  ActivePreset p;
  ASSERT_TRUE(GetActivePreset("ch4-attractor", &p).ok());
  ActiveWorld w;
  ASSERT_TRUE(MakeActiveWorld(p, 1, &w).ok());
  ActiveRunOptions o;
  o.setup = p.planner_setup;
  o.steps = 100;
  ActiveRunResult r;
  o.planner = "nope";
  const Status bad = RunActiveSlam(w, o, &r);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("mpc+attractor"), std::string::npos);
  for (const char* name : {"random", "fixed", "mpc"}) {
    o.planner = name;
    ASSERT_TRUE(RunActiveSlam(w, o, &r).ok()) << name;
    // The first look from the exactly known start gives each of the 3
    // features a bearing sigma of 1 deg, so their mean bearing 1 / sqrt(3)
    // deg. Later looks narrow the features' covariance; the bearing sigma is
    // re-taken at the moved means, so allow 5 % for that.
    EXPECT_EQ(r.start_features, 3) << name;
    EXPECT_NEAR(r.start_rotation_sigma0_rad,
                p.planner_setup.slam.sensor.sigma_bearing_rad / std::sqrt(3.0),
                1e-9)
        << name;
    EXPECT_GT(r.start_rotation_sigma_rad, 0.0) << name;
    EXPECT_LE(r.start_rotation_sigma_rad, 1.05 * r.start_rotation_sigma0_rad)
        << name;
    EXPECT_GT(r.start_rotation_trace_per_row, 0.0) << name;
    EXPECT_LT(r.start_rotation_trace_per_row, r.final_trace_per_row) << name;
    EXPECT_GT(r.start_conditional_trace_per_row, 0.0) << name;
    EXPECT_LT(r.start_conditional_trace_per_row, r.final_trace_per_row) << name;
    EXPECT_EQ(r.records.size(), 100u);
    EXPECT_GE(r.features_found, 3) << name;
    EXPECT_GT(r.coverage_pct, 0.0);
    EXPECT_GT(r.final_trace_per_row, 0.0);
    // The estimate stays near the truth (3 sigma on x, y).
    const ActiveStepRecord& last = r.records.back();
    const Eigen::Vector2d err =
        last.estimated_pose.head<2>() - last.true_pose.head<2>();
    const Eigen::Matrix2d P = r.covariance.topLeftCorner<2, 2>();
    EXPECT_LT(err.dot(P.inverse() * err), 13.8) << name;  // chi2(2) 99.9 %
  }
}

}  // namespace
}  // namespace splam
