// Bearing-only target planning: the analytic Jacobian against autodiff of
// the one bearing model, objectives against Eigen, the planner registry,
// decentralised <= centralised, refinement never worse and never infeasible.
#include "planning/target_planning.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

namespace splam {
namespace {

TEST(TargetPlanningTest, JacobianMatchesAutodiffOfObserveBearing) {
  using Jet = ceres::Jet<double, 2>;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d pose(u(rng), u(rng), u(rng));
    // Include targets straight behind the robot (bearing near +-pi).
    Eigen::Vector2d target(u(rng), u(rng));
    if (i % 10 == 0) {
      target = pose.head<2>() -
               3.0 * Eigen::Vector2d(std::cos(pose(2)), std::sin(pose(2))) +
               Eigen::Vector2d(0, 1e-7);
    }
    const Vector3<Jet> pose_jet(Jet(pose(0)), Jet(pose(1)), Jet(pose(2)));
    const Vector2<Jet> target_jet(Jet(target(0), 0), Jet(target(1), 1));
    const Jet h = ObserveBearing<Jet>(pose_jet, target_jet);
    const Eigen::Matrix<double, 1, 2> H =
        BearingTargetJacobian<double>(pose, target);
    EXPECT_NEAR(H(0), h.v(0), 1e-9 * (1 + std::abs(h.v(0))));
    EXPECT_NEAR(H(1), h.v(1), 1e-9 * (1 + std::abs(h.v(1))));
  }
}

TEST(TargetPlanningTest, ObjectivesMatchEigen) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 50; ++i) {
    std::vector<Eigen::MatrixXd> blocks;
    std::vector<double> abc;
    for (int j = 0; j < 3; ++j) {
      Eigen::Matrix2d A;
      A << u(rng), u(rng), u(rng), u(rng);
      const Eigen::Matrix2d m =
          A * A.transpose() + 0.1 * Eigen::Matrix2d::Identity();
      blocks.push_back(m);
      abc.insert(abc.end(), {m(0, 0), m(0, 1), m(1, 1)});
    }
    double min_eig = 1e300, trace = 0, logdet = 0;
    for (const auto& m : blocks) {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m);
      min_eig = std::min(min_eig, es.eigenvalues()(0));
      trace -= m.inverse().trace();
      logdet += std::log(m.determinant());
    }
    EXPECT_NEAR(EvaluateObjective(ObjectiveKind::kMinEigenvalue, blocks),
                min_eig, 1e-12);
    EXPECT_NEAR(EvaluateObjective(ObjectiveKind::kTrace, blocks), trace,
                1e-9 * std::abs(trace));
    EXPECT_NEAR(EvaluateObjective(ObjectiveKind::kLogDet, blocks), logdet,
                1e-9 * (1 + std::abs(logdet)));
    EXPECT_NEAR(
        BearingTargetObjective(ObjectiveKind::kMinEigenvalue, abc.data(), 3),
        min_eig, 1e-12);
    EXPECT_NEAR(BearingTargetObjective(ObjectiveKind::kTrace, abc.data(), 3),
                trace, 1e-9 * std::abs(trace));
    EXPECT_NEAR(BearingTargetObjective(ObjectiveKind::kLogDet, abc.data(), 3),
                logdet, 1e-9 * (1 + std::abs(logdet)));
  }
  ObjectiveKind kind;
  EXPECT_TRUE(ParseObjective("logdet", &kind).ok());
  EXPECT_EQ(kind, ObjectiveKind::kLogDet);
  EXPECT_FALSE(ParseObjective("det", &kind).ok());
}

TEST(TargetPlanningTest, PredictedInformationIsHtH) {
  // One step straight along +x from the origin with a target at (12, 5):
  // after 10 sub-steps at 2 m/s the robot is at (2, 0).
  BearingRobotSpec spec;
  double info[3] = {0, 0, 0}, gained = 0;
  Eigen::Vector3d pose(0, 0, 0);
  ASSERT_TRUE(PredictBearingStep<double>(spec, 0.0, {Eigen::Vector2d(12, 5)},
                                         {}, &pose, info, &gained));
  EXPECT_NEAR(pose(0), 2.0, 1e-12);
  const double dx = 10, dy = 5, r2 = dx * dx + dy * dy;
  const double s2 = spec.bearing_sigma_rad * spec.bearing_sigma_rad;
  EXPECT_NEAR(info[0], dy * dy / (r2 * r2) / s2, 1e-12);
  EXPECT_NEAR(info[1], -dx * dy / (r2 * r2) / s2, 1e-12);
  EXPECT_NEAR(info[2], dx * dx / (r2 * r2) / s2, 1e-12);
  EXPECT_NEAR(gained, 1.0 / r2 / s2, 1e-12);
  // Behind the robot (outside +-pi/2) or beyond 20 m: nothing.
  double none[3] = {0, 0, 0};
  pose = Eigen::Vector3d(0, 0, 0);
  ASSERT_TRUE(PredictBearingStep<double>(
      spec, 0.0, {Eigen::Vector2d(-5, 1), Eigen::Vector2d(40, 0)}, {}, &pose,
      none, &gained));
  EXPECT_EQ(none[0], 0.0);
}

Belief TwoRobotBelief() {
  Belief belief;
  belief.agent_states = {Eigen::Vector3d(-10, -8, 0.6),
                         Eigen::Vector3d(12, -6, 2.2)};
  belief.feature_means = {Eigen::Vector2d(0, 5), Eigen::Vector2d(4, -2)};
  Eigen::Matrix2d a, b;
  a << 0.3, 0.1, 0.1, 0.08;
  b << 0.1, -0.02, -0.02, 0.2;
  belief.feature_information = {a, b};
  return belief;
}

PlanningConstraints Zones(const Belief& belief, double radius) {
  PlanningConstraints c;
  for (const auto& m : belief.feature_means) c.no_go.push_back({m, radius});
  return c;
}

TargetPlanningSetup TwoRobotSetup(int options, int horizon) {
  TargetPlanningSetup setup;
  BearingRobotSpec spec;
  spec.num_options = options;
  setup.robots = {spec, spec};
  setup.eets.horizon = horizon;
  return setup;
}

TEST(TargetPlanningTest, RegistryKnowsThePlannersAndRejectsUnknownNames) {
  const auto names = TargetPlanners().Names();
  for (const char* n : {"eets", "eets+refine", "decentralised", "fixed"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  }
  std::unique_ptr<Planner> planner;
  const Status s =
      TargetPlanners().Create("sqp", TwoRobotSetup(3, 3), &planner);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("eets+refine"), std::string::npos) << s.message();
}

TEST(TargetPlanningTest, BadBeliefIsAnErrorAndLeavesTheResultAlone) {
  std::unique_ptr<Planner> planner;
  ASSERT_TRUE(
      TargetPlanners().Create("eets", TwoRobotSetup(3, 3), &planner).ok());
  Belief belief = TwoRobotBelief();
  belief.feature_information[1](0, 0) = -1.0;  // not positive definite
  PlanResult result;
  result.controls = {Eigen::Vector2d(7, 7)};
  const Status s = planner->Plan(belief, Zones(belief, 2.0), &result);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("feature 1"), std::string::npos) << s.message();
  EXPECT_EQ(result.controls.size(), 1u);
  belief = TwoRobotBelief();
  belief.agent_states.pop_back();
  EXPECT_FALSE(planner->Plan(belief, Zones(belief, 2.0), &result).ok());
  belief = TwoRobotBelief();
  belief.feature_means[0](1) = std::nan("");
  EXPECT_FALSE(planner->Plan(belief, Zones(belief, 2.0), &result).ok());
}

TEST(TargetPlanningTest, CentralisedBeatsDecentralisedAndRefinementNeverLoses) {
  int refined_better = 0;
  for (int trial = 0; trial < 8; ++trial) {
    Belief belief = TwoRobotBelief();
    belief.agent_states[0](2) += 0.7 * trial;
    belief.agent_states[1](0) -= 1.5 * trial;
    const PlanningConstraints zones = Zones(belief, 2.0);
    const TargetPlanningSetup setup = TwoRobotSetup(3, 3);
    std::unique_ptr<Planner> eets, refine, decentralised;
    ASSERT_TRUE(TargetPlanners().Create("eets", setup, &eets).ok());
    ASSERT_TRUE(TargetPlanners().Create("eets+refine", setup, &refine).ok());
    ASSERT_TRUE(
        TargetPlanners().Create("decentralised", setup, &decentralised).ok());
    PlanResult e, r, d;
    ASSERT_TRUE(eets->Plan(belief, zones, &e).ok());
    ASSERT_TRUE(refine->Plan(belief, zones, &r).ok());
    ASSERT_TRUE(decentralised->Plan(belief, zones, &d).ok());
    if (e.summary.stop_reason != StopReason::kSearched) continue;
    // The decentralised joint sequence is one leaf of the joint tree.
    EXPECT_GE(e.summary.best_value, d.summary.best_value) << trial;
    EXPECT_GE(r.summary.best_value, e.summary.best_value) << trial;
    // The refined sequence is feasible and its value is what it claims.
    std::unique_ptr<BearingTargetModel> model;
    ASSERT_TRUE(MakeBearingTargetModel(setup, belief, zones, {}, &model).ok());
    std::vector<std::vector<double>> rates;
    for (const auto& step : r.sequence) {
      rates.push_back({step[0](1), step[1](1)});
      for (const auto& c : step) {
        EXPECT_LE(std::abs(c(1)), setup.robots[0].max_turn_rate_radps + 1e-12);
      }
    }
    BearingTargetModel::JointNode end;
    ASSERT_TRUE(SimulateTurnRates(*model, rates, &end));
    EXPECT_NEAR(model->Value(end), r.summary.best_value,
                1e-9 * std::abs(r.summary.best_value));
    if (r.summary.best_value > e.summary.best_value * (1 + 1e-6)) {
      ++refined_better;
    }
  }
  EXPECT_GE(refined_better, 1) << "refinement never improved on EETS";
}

}  // namespace
}  // namespace splam
