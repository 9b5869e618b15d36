#include "planning/mode_machine.h"

#include <gtest/gtest.h>

namespace splam {
namespace {

PointSensor Sensor() {
  PointSensor s;
  s.max_range_m = 5.0;
  s.fov_half_angle_rad = kPi / 4.0;
  return s;
}

// Robot at the origin facing +x; features behind it (not in view) unless
// stated.
ModeInput Input(double robot, std::vector<double> eig,
                std::vector<Eigen::Vector2d> where) {
  ModeInput in;
  in.pose = Eigen::Vector3d(0, 0, 0);
  in.robot_max_eigenvalue = robot;
  in.feature_max_eigenvalue = std::move(eig);
  in.features = std::move(where);
  return in;
}

// A grid with every point explored (stage (ii)).
ExplorationGrid Explored() {
  ExplorationGrid grid(10.0, 2.5);
  PointSensor all = Sensor();
  all.max_range_m = 100.0;
  all.fov_half_angle_rad = kPi;
  grid.RemoveSeen(Eigen::Vector3d(0, 0, 0), all);
  return grid;
}

TEST(ExplorationGridTest, SpacingAndRemoval) {
  ExplorationGrid grid(10.0, 2.5);
  EXPECT_EQ(grid.total(), 64);
  EXPECT_EQ(grid.CoveragePct(), 0.0);
  const int removed = grid.RemoveSeen(Eigen::Vector3d(0, 0, 0), Sensor());
  EXPECT_GT(removed, 0);
  for (const Eigen::Vector2d& p : grid.remaining()) {
    EXPECT_FALSE(Sensor().Sees(Eigen::Vector3d(0, 0, 0), p));
  }
  EXPECT_NEAR(grid.CoveragePct(), 100.0 * removed / 64, 1e-12);
  EXPECT_EQ(grid.RemoveSeen(Eigen::Vector3d(0, 0, 0), Sensor()), 0);
}

TEST(ExplorationGridTest, RangeRuleRemovesTheDisc) {
  ExplorationGrid grid(10.0, 2.5);
  // Cell centres at +-1.25, +-3.75, ...: only the 4 at (+-1.25, +-1.25) are
  // within 3 m of the origin (|(1.25, 3.75)| = 3.95).
  EXPECT_EQ(grid.RemoveInRange(Eigen::Vector2d(0, 0), 3.0), 4);
  EXPECT_EQ(grid.remaining().size(), 60u);
  for (const Eigen::Vector2d& p : grid.remaining()) EXPECT_GT(p.norm(), 3.0);
  EXPECT_NEAR(grid.CoveragePct(), 100.0 * 4 / 64, 1e-12);
}

TEST(ModeMachineTest, LostRobotImprovesLocalisationOnNearestWellDefined) {
  ModeMachine m(ModeThresholds(), Sensor());
  ExplorationGrid grid(10.0, 2.5);
  const auto in = Input(0.15, {0.01, 0.5, 0.015}, {{-6, 0}, {-1, 0}, {-3, 0}});
  const ModeDecision& d = m.Step(0, in, grid);
  EXPECT_EQ(d.mode, ActiveMode::kImproveLocalisation);
  EXPECT_EQ(d.feature, 2);  // nearest with max eig < 0.02
  ASSERT_EQ(m.transitions().size(), 1u);
  EXPECT_NE(m.transitions()[0].reason.find("0.15 > 0.1"), std::string::npos)
      << m.transitions()[0].reason;
}

TEST(ModeMachineTest, FallbackToBestDefinedWhenNoneIsWellDefined) {
  ModeMachine m(ModeThresholds(), Sensor());
  ExplorationGrid grid(10.0, 2.5);
  const auto in = Input(0.15, {0.05, 0.5, 0.04}, {{-1, 0}, {-2, 0}, {-6, 0}});
  EXPECT_EQ(m.Step(0, in, grid).feature, 2);  // smallest uncertainty
}

TEST(ModeMachineTest, PoorFeatureWithGoodRobotImprovesMap) {
  ModeMachine m(ModeThresholds(), Sensor());
  ExplorationGrid grid(10.0, 2.5);
  const auto in = Input(0.05, {0.3, 0.01, 0.25}, {{-6, 0}, {-1, 0}, {-3, 0}});
  const ModeDecision& d = m.Step(0, in, grid);
  EXPECT_EQ(d.mode, ActiveMode::kImproveMap);
  EXPECT_EQ(d.feature, 2);  // nearest poorly-defined (> 0.2)
  EXPECT_EQ(d.reference, Eigen::Vector2d(-3, 0));
}

TEST(ModeMachineTest, EverythingGoodExploresNearestPointThenStageTwo) {
  ModeMachine m(ModeThresholds(), Sensor());
  ExplorationGrid grid(10.0, 2.5);
  grid.RemoveSeen(Eigen::Vector3d(0, 0, 0), Sensor());
  const auto in = Input(0.05, {0.01, 0.1}, {{-6, 0}, {-1, 0}});
  const ModeDecision& d = m.Step(0, in, grid);
  EXPECT_EQ(d.mode, ActiveMode::kExplore);
  EXPECT_EQ(d.reference, grid.remaining()[grid.Nearest({0, 0})]);
  // Stage (ii): nothing left to explore -> improve map, never explore.
  const ExplorationGrid empty = Explored();
  ASSERT_TRUE(empty.remaining().empty());
  const ModeDecision& e = m.Step(1, in, empty);
  EXPECT_EQ(e.mode, ActiveMode::kImproveMap);
  EXPECT_EQ(e.feature, 1);  // the largest uncertainty (none above 0.2)
  ASSERT_EQ(m.transitions().size(), 2u);
  EXPECT_EQ(m.transitions()[1].from, ActiveMode::kExplore);
  EXPECT_EQ(m.transitions()[1].step, 1);
}

// Stage (ii) tour: every feature once, worst first, then a new round. Each
// reference is "reached" by turning the robot towards it (all within range).
TEST(ModeMachineTest, StageTwoToursTheFeaturesWorstFirst) {
  const ExplorationGrid empty = Explored();
  ASSERT_TRUE(empty.remaining().empty());
  const std::vector<Eigen::Vector2d> where = {{0, 3}, {-3, 0}, {0, -3}};
  const std::vector<double> eig = {0.05, 0.1, 0.08};
  auto look_at = [&](int j) {
    ModeInput in = Input(0.01, eig, where);
    in.pose(2) = std::atan2(where[j](1), where[j](0));
    return in;
  };
  for (bool tour : {true, false}) {
    ModeThresholds t;
    t.stage_two_tour = tour;
    ModeMachine m(t, Sensor());
    // Facing +x: no feature in view. First choice: the worst (feature 1).
    std::vector<int> order = {
        m.Step(0, Input(0.01, eig, where), empty).feature};
    for (int k = 1; k < 7; ++k) {
      // Look at the current reference: reached, so the machine decides again.
      order.push_back(m.Step(k, look_at(order.back()), empty).feature);
    }
    EXPECT_EQ(m.current().mode, ActiveMode::kImproveMap);
    if (tour) {
      EXPECT_EQ(order, (std::vector<int>{1, 2, 0, 1, 2, 0, 1}));
      EXPECT_NE(m.current().reason.find("tour"), std::string::npos)
          << m.current().reason;
    } else {
      EXPECT_EQ(order, (std::vector<int>(7, 1)));  // the worst, forever
    }
  }
}

TEST(ModeMachineTest, HoldsModeUntilReachedOrLost) {
  ModeThresholds t;
  ModeMachine m(t, Sensor());
  ExplorationGrid grid(10.0, 2.5);
  // Improve map on the feature behind the robot.
  auto in = Input(0.05, {0.3, 0.01}, {{-3, 0}, {-2, 0.5}});
  ASSERT_EQ(m.Step(0, in, grid).mode, ActiveMode::kImproveMap);
  // Feature 0 shrinks but is not yet in view: the mode is kept.
  in.feature_max_eigenvalue = {0.1, 0.01};
  EXPECT_EQ(m.Step(1, in, grid).mode, ActiveMode::kImproveMap);
  // Event b: the robot is lost -> improve localisation at once.
  in.robot_max_eigenvalue = 0.12;
  const ModeDecision& d = m.Step(2, in, grid);
  EXPECT_EQ(d.mode, ActiveMode::kImproveLocalisation);
  EXPECT_EQ(d.feature, 1);
  EXPECT_EQ(d.reason.rfind("event b", 0), 0u) << d.reason;
  // Still lost, reference not reached: kept (no new log entry).
  EXPECT_EQ(m.Step(3, in, grid).mode, ActiveMode::kImproveLocalisation);
  EXPECT_EQ(m.transitions().size(), 2u);
  // Event a: the robot turns round, feature 1 in view; robot fine again and
  // the map is fine -> explore.
  in.pose = Eigen::Vector3d(0, 0, kPi);
  in.robot_max_eigenvalue = 0.05;
  grid.RemoveSeen(in.pose, Sensor());
  EXPECT_EQ(m.Step(4, in, grid).mode, ActiveMode::kExplore);
  EXPECT_EQ(m.transitions().size(), 3u);
  EXPECT_EQ(m.transitions().back().reason.rfind("event a", 0), 0u);
}

// Hysteresis: with localise_release 0.5 the robot, once improving its
// localisation, keeps at it on reaching its reference until it is below
// 0.05 (half the 0.1 threshold); with the thesis' 1 it leaves at 0.08.
TEST(ModeMachineTest, LocaliseReleaseKeepsLocalisingBelowTheThreshold) {
  for (double release : {1.0, 0.5}) {
    ModeThresholds t;
    t.localise_release = release;
    ModeMachine m(t, Sensor());
    ExplorationGrid grid(10.0, 2.5);
    // Lost, a well-defined feature behind the robot.
    auto in = Input(0.12, {0.01}, {{-2, 0}});
    ASSERT_EQ(m.Step(0, in, grid).mode, ActiveMode::kImproveLocalisation);
    // Turned round: the feature is in view (reached) at 0.08.
    in.pose = Eigen::Vector3d(0, 0, kPi);
    in.robot_max_eigenvalue = 0.08;
    grid.RemoveSeen(in.pose, Sensor());
    const ModeDecision& d = m.Step(1, in, grid);
    if (release == 1.0) {
      EXPECT_EQ(d.mode, ActiveMode::kExplore);
    } else {
      EXPECT_EQ(d.mode, ActiveMode::kImproveLocalisation);
      EXPECT_NE(d.reason.find("> 0.05"), std::string::npos) << d.reason;
      // Below the release: explore.
      in.robot_max_eigenvalue = 0.04;
      EXPECT_EQ(m.Step(2, in, grid).mode, ActiveMode::kExplore);
    }
    // Outside improve localisation the threshold is still 0.1: at 0.08 the
    // next decision (the exploration point reached: removed) explores again.
    in.robot_max_eigenvalue = 0.08;
    ASSERT_EQ(m.current().mode, ActiveMode::kExplore);
    ASSERT_EQ(grid.RemoveInRange(m.current().reference, 0.01), 1);
    const ModeDecision& next = m.Step(3, in, grid);
    EXPECT_EQ(next.mode, ActiveMode::kExplore);
    EXPECT_EQ(next.reason.rfind("event a", 0), 0u) << next.reason;
  }
  ModeThresholds bad;
  std::string error;
  bad.localise_release = 0.0;
  EXPECT_FALSE(bad.IsValid(&error));
  bad.localise_release = 1.5;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("localise_release"), std::string::npos) << error;
}

TEST(ModeMachineTest, ThresholdsAreConfigurableAndValidated) {
  ModeThresholds t;
  t.localise_robot = 0.5;
  ModeMachine m(t, Sensor());
  ExplorationGrid grid(10.0, 2.5);
  // 0.15 is lost with the thesis' 0.1 but fine with 0.5.
  EXPECT_EQ(m.Step(0, Input(0.15, {0.01}, {Eigen::Vector2d(-1, 0)}), grid).mode,
            ActiveMode::kExplore);
  std::string error;
  EXPECT_TRUE(t.IsValid(&error));
  t.well_defined = 0.3;  // above poorly_defined
  EXPECT_FALSE(t.IsValid(&error));
  t = ModeThresholds();
  t.map_feature = -1;
  EXPECT_FALSE(t.IsValid(&error));
}

}  // namespace
}  // namespace splam
