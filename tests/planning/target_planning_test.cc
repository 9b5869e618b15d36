// Bearing-only target planning: the analytic Jacobian against autodiff of
// the one bearing model, objectives against Eigen, the planner registry,
// decentralised <= centralised, refinement never worse and never infeasible.
#include "planning/target_planning.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <limits>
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
  ASSERT_TRUE(PredictBearingStep<double>(spec, 0.0, {Eigen::Vector3d(12, 5, 0)},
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
      spec, 0.0, {Eigen::Vector3d(-5, 1, 0), Eigen::Vector3d(40, 0, 0)}, {},
      &pose, none, &gained));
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
    // Refinement's predictions are counted on top of the same search's: the
    // start sequence (3 steps x 2 robots), at least one cost evaluation (as
    // many) and the check of the end sequence.
    EXPECT_EQ(r.summary.predictions,
              e.summary.predictions + r.summary.refine_predictions);
    EXPECT_EQ(r.summary.agent_predictions,
              e.summary.agent_predictions + r.summary.refine_predictions);
    EXPECT_GT(r.summary.refine_predictions, 2 * 3 * 2) << trial;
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
    ASSERT_TRUE(SimulateControls(*model, rates, &end));
    EXPECT_NEAR(model->Value(end), r.summary.best_value,
                1e-9 * std::abs(r.summary.best_value));
    if (r.summary.best_value > e.summary.best_value * (1 + 1e-6)) {
      ++refined_better;
    }
  }
  EXPECT_GE(refined_better, 1) << "refinement never improved on EETS";
}

// ---- UAV model (thesis 3.8.2) ----

BearingRobotSpec UavSpec(double altitude, int options = 3) {
  BearingRobotSpec spec;
  spec.kind = TargetRobotKind::kUav;
  spec.speed_mps = 30.0;
  spec.max_bank_rad = kPi / 6;
  spec.altitude_m = altitude;
  spec.fov_half_angle_rad = kPi / 12;
  spec.bearing_sigma_rad = kPi / 36;
  spec.num_options = options;
  return spec;
}

TEST(UavTargetPlanningTest, PredictedInformationIsHtHOfTheCameraModel) {
  using Jet = ceres::Jet<double, 3>;
  const BearingRobotSpec spec = UavSpec(200.0);
  // Bank right: after one step the camera faces left of the track; put the
  // target in the middle of the footprint (slightly off its centre).
  const double bank = spec.Control(2);
  EXPECT_NEAR(bank, kPi / 6, 1e-15);
  Eigen::Vector3d end(0, 0, 0.4);
  for (int s = 0; s < spec.substeps; ++s) {
    end = UnicycleStep<double>(end, spec.speed_mps, spec.TurnRate(bank),
                               spec.dt_s / spec.substeps);
  }
  const Vector6<double> uav =
      UavState<double>(end, spec.altitude_m, bank, spec.pitch_rad);
  const Eigen::Vector2d c = CameraFootprintCentre<double>(uav, 1.5);
  const Eigen::Vector3d target(c.x() + 20, c.y() - 10, 1.5);
  std::vector<double> info(6, 0.0);
  double gained = 0;
  Eigen::Vector3d pose(0, 0, 0.4);
  ASSERT_TRUE(PredictBearingStep<double>(spec, bank, {target}, {}, &pose,
                                         info.data(), &gained));
  EXPECT_NEAR((pose - end).norm(), 0.0, 1e-9);
  const Vector3<Jet> t(Jet(target(0), 0), Jet(target(1), 1), Jet(target(2), 2));
  const Vector2<Jet> h = ObserveUavCamera<Jet>(uav.cast<Jet>(), t);
  Eigen::Matrix<double, 2, 3> H;
  H.row(0) = h(0).v.transpose();
  H.row(1) = h(1).v.transpose();
  const Eigen::Matrix3d expected =
      H.transpose() * H / (spec.bearing_sigma_rad * spec.bearing_sigma_rad);
  for (int r = 0; r < 3; ++r) {
    for (int col = r; col < 3; ++col) {
      EXPECT_NEAR(info[PackedIndex(3, r, col)], expected(r, col),
                  1e-9 * expected.norm());
    }
  }
  EXPECT_NEAR(gained, expected.trace(), 1e-9 * expected.trace());
  // Level flight does not see it; nothing is added.
  std::vector<double> none(6, 0.0);
  pose = Eigen::Vector3d(0, 0, 0.4);
  ASSERT_TRUE(PredictBearingStep<double>(spec, 0.0, {target}, {}, &pose,
                                         none.data(), &gained));
  for (double v : none) EXPECT_EQ(v, 0.0);
}

TEST(UavTargetPlanningTest, ObjectivesOn3x3InformationMatchEigen) {
  using Jet = ceres::Jet<double, 6>;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    std::vector<Eigen::MatrixXd> blocks;
    std::vector<double> packed;
    for (int j = 0; j < 3; ++j) {
      Eigen::Matrix3d A = Eigen::Matrix3d::NullaryExpr([&] { return u(rng); });
      Eigen::Matrix3d m =
          A * A.transpose() + 0.01 * Eigen::Matrix3d::Identity();
      if (i % 10 == 0) m = 0.3 * Eigen::Matrix3d::Identity();  // repeated
      if (i % 10 == 1) m = Eigen::Vector3d(2.0, 0.1, 0.1).asDiagonal();
      blocks.push_back(m);
      for (int r = 0; r < 3; ++r) {
        for (int c = r; c < 3; ++c) packed.push_back(m(r, c));
      }
    }
    const double scale = 1 + blocks[0].norm();
    for (ObjectiveKind kind : {ObjectiveKind::kMinEigenvalue,
                               ObjectiveKind::kTrace, ObjectiveKind::kLogDet}) {
      const double expected = EvaluateObjective(kind, blocks);
      EXPECT_NEAR(BearingTargetObjective(kind, packed.data(), 3, 3), expected,
                  1e-9 * (scale + std::abs(expected)))
          << i << " " << ObjectiveName(kind);
    }
    // The gradient of the closed-form min eigenvalue (refinement uses it):
    // v v^T for the eigenvector v, off-diagonal entries counted twice.
    if (i % 10 > 1) {
      Jet m[6];
      for (int k = 0; k < 6; ++k) m[k] = Jet(packed[k], k);
      const Jet e = SymmetricMinEigenvalue3(m);
      const Eigen::Matrix3d m0 = blocks[0];
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m0);
      const Eigen::Vector3d v = es.eigenvectors().col(0);
      for (int r = 0, k = 0; r < 3; ++r) {
        for (int c = r; c < 3; ++c, ++k) {
          const double expected = (r == c ? 1.0 : 2.0) * v(r) * v(c);
          EXPECT_NEAR(e.v(k), expected, 1e-6) << i << " " << r << c;
        }
      }
    }
  }
}

TEST(UavTargetPlanningTest, NoGoPruningNeverYieldsAnInfeasibleControl) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0, searched = 0;
  for (int trial = 0; trial < 24; ++trial) {
    TargetPlanningSetup setup;
    setup.robots = {UavSpec(200.0), UavSpec(250.0)};
    setup.eets.horizon = 1 + trial % 3;
    Belief belief;
    PlanningConstraints zones;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d t(300 * u(rng), 300 * u(rng), 0);
      belief.feature_means.push_back(t);
      belief.feature_information.push_back(Eigen::Matrix3d::Identity() *
                                           (1e-3 + 1e-3 * (1 + u(rng))));
      // Zones of 60-160 m: a UAV with a 159 m turn radius heading at one
      // often cannot avoid it.
      zones.no_go.push_back({t.head<2>(), 110 + 50 * u(rng)});
    }
    for (int a = 0; a < 2; ++a) {
      // Start 30-150 m outside a zone (others may overlap), heading anywhere.
      const Eigen::Vector2d near =
          belief.feature_means[a].head<2>() +
          (zones.no_go[a].radius_m + 90 + 60 * u(rng)) *
              Eigen::Vector2d(std::cos(3 * u(rng)), std::sin(3 * u(rng)));
      belief.agent_states.push_back(
          Eigen::Vector3d(near.x(), near.y(), kPi * u(rng)));
    }
    std::unique_ptr<BearingTargetModel> model;
    ASSERT_TRUE(MakeBearingTargetModel(setup, belief, zones, {}, &model).ok());
    for (const char* name : {"eets", "eets+refine", "decentralised"}) {
      std::unique_ptr<Planner> planner;
      ASSERT_TRUE(TargetPlanners().Create(name, setup, &planner).ok());
      PlanResult plan;
      ASSERT_TRUE(planner->Plan(belief, zones, &plan).ok()) << name;
      ASSERT_EQ(plan.controls.size(), 2u);
      for (const auto& c : plan.controls) {
        EXPECT_LE(std::abs(c(1)), kPi / 6 + 1e-12) << name;
      }
      if (plan.summary.stop_reason == StopReason::kNoFeasibleControl) continue;
      ++checked;
      // The first control, held one step, never enters a zone; a searched
      // plan is feasible over its whole horizon.
      BearingTargetModel::JointNode end;
      EXPECT_TRUE(SimulateControls(
          *model, {{plan.controls[0](1), plan.controls[1](1)}}, &end))
          << name << " trial " << trial;
      // A UAV that had a clear loiter circle keeps one.
      for (int a = 0; a < 2; ++a) {
        const BearingRobotSpec& spec = setup.robots[a];
        Eigen::Vector3d pose = belief.agent_states[a];
        const double before = LoiterClearance(spec, pose, zones.no_go);
        double info[18] = {0}, gained = 0;
        PredictBearingStep<double>(spec, plan.controls[a](1), model->targets(),
                                   zones.no_go, &pose, info, &gained);
        if (before >= 0.0) {
          EXPECT_GE(LoiterClearance(spec, pose, zones.no_go), 0.0)
              << name << " trial " << trial << " uav " << a;
        }
      }
      if (plan.summary.stop_reason == StopReason::kSearched) {
        ++searched;
        std::vector<std::vector<double>> sequence;
        for (const auto& step : plan.sequence) {
          sequence.push_back({step[0](1), step[1](1)});
        }
        EXPECT_TRUE(SimulateControls(*model, sequence, &end))
            << name << " trial " << trial;
      }
    }
  }
  EXPECT_GE(checked, 20);
  EXPECT_GT(searched, 5);
}

// Worst margin of one UAV's option sequence (hold 1): min over the steps of
// the zone clearance over the step's sub-steps and the loiter clearance at
// its end; written out here as the brute-force oracle of EscapeOptions.
double WorstMargin(const BearingRobotSpec& spec, Eigen::Vector3d pose,
                   const std::vector<int>& options,
                   const std::vector<Eigen::Vector3d>& targets,
                   const std::vector<NoGoZone>& zones) {
  double worst = std::numeric_limits<double>::infinity();
  for (int option : options) {
    double info[3 * 6] = {0}, gained = 0;
    double clearance = std::numeric_limits<double>::infinity();
    PredictBearingStep<double>(spec, spec.Control(option), targets, zones,
                               &pose, info, &gained, &clearance);
    worst = std::min({worst, clearance, LoiterClearance(spec, pose, zones)});
  }
  return worst;
}

// A UAV inside a zone, heading for its centre: every branch is pruned, and
// the planners then take the sequence that leaves the zone with the largest
// worst margin (checked against all 27 sequences), not option 0 (a full
// bank to the left, towards the centre here), which the fallback used to be.
TEST(UavTargetPlanningTest, TrappedUavTakesTheEscapeWithTheBestMargin) {
  TargetPlanningSetup setup;
  setup.robots = {UavSpec(200.0)};
  setup.eets.horizon = 3;
  Belief belief;
  belief.feature_means = {Eigen::Vector3d(0, 0, 0)};
  belief.feature_information = {Eigen::Matrix3d::Identity() * 1e-3};
  belief.agent_states = {Eigen::Vector3d(60, 20, kPi)};
  PlanningConstraints zones;
  zones.no_go = {{Eigen::Vector2d(0, 0), 150.0}};
  const std::vector<Eigen::Vector3d> targets = {Eigen::Vector3d(0, 0, 0)};
  const BearingRobotSpec& spec = setup.robots[0];
  double best = -std::numeric_limits<double>::infinity();
  for (int code = 0; code < 27; ++code) {
    best = std::max(best, WorstMargin(spec, belief.agent_states[0],
                                      {code % 3, code / 3 % 3, code / 9},
                                      targets, zones.no_go));
  }
  const double hold_left = WorstMargin(spec, belief.agent_states[0], {0, 0, 0},
                                       targets, zones.no_go);
  ASSERT_GT(best, hold_left + 10.0);  // the test can tell the two apart
  for (const char* name : {"eets", "decentralised"}) {
    std::unique_ptr<Planner> planner;
    ASSERT_TRUE(TargetPlanners().Create(name, setup, &planner).ok());
    PlanResult plan;
    ASSERT_TRUE(planner->Plan(belief, zones, &plan).ok()) << name;
    EXPECT_EQ(plan.summary.stop_reason, StopReason::kNoFeasibleControl) << name;
    ASSERT_EQ(plan.sequence.size(), 3u) << name;
    std::vector<int> options;
    for (const auto& step : plan.sequence) {
      int option = -1;
      for (int k = 0; k < spec.num_options; ++k) {
        if (std::abs(spec.Control(k) - step[0](1)) < 1e-12) option = k;
      }
      ASSERT_GE(option, 0) << name << ": not one of the options";
      options.push_back(option);
    }
    EXPECT_NEAR(WorstMargin(spec, belief.agent_states[0], options, targets,
                            zones.no_go),
                best, 1e-9)
        << name;
  }
}

TEST(UavTargetPlanningTest, MixedTargetDimensionsAreAnError) {
  TargetPlanningSetup setup;
  setup.robots = {UavSpec(200.0), BearingRobotSpec{}};
  Belief belief;
  belief.agent_states = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
  belief.feature_means = {Eigen::Vector3d(100, 0, 0)};
  belief.feature_information = {Eigen::Matrix3d::Identity()};
  std::unique_ptr<BearingTargetModel> model;
  EXPECT_FALSE(MakeBearingTargetModel(setup, belief, {}, {}, &model).ok());
  setup.robots = {UavSpec(200.0), UavSpec(250.0)};
  belief.feature_means = {Eigen::Vector2d(100, 0)};
  belief.feature_information = {Eigen::Matrix2d::Identity()};
  const Status s = MakeBearingTargetModel(setup, belief, {}, {}, &model);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("3D"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace splam
