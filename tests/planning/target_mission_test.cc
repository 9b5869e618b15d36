// The receding-horizon mission on the 3.8.1 world: no planned no-go entry,
// information grows, EETS beats the fixed path, the filter stays consistent.
#include "planning/target_mission.h"

#include <gtest/gtest.h>

#include "factors/chi_square.h"

namespace splam {
namespace {

TEST(TargetMissionTest, EetsLocalisesTargetsWithoutEnteringNoGoZones) {
  const int trials = 6, steps = 20;
  double eets_info = 0, fixed_info = 0;
  std::vector<double> nees;
  for (int k = 0; k < trials; ++k) {
    TargetScenario2d world;
    ASSERT_TRUE(MakeTargetScenario2d({}, 100 + k, &world).ok());
    for (const char* planner : {"eets", "fixed"}) {
      TargetMissionOptions options;
      options.planner = planner;
      options.steps = steps;
      options.seed = 500 + k;
      TargetMissionResult r;
      const Status s = RunTargetMission(world, options, &r);
      ASSERT_TRUE(s.ok()) << s.message();
      ASSERT_EQ(r.info_per_step.size(), steps + 1u);
      ASSERT_EQ(r.trajectories.size(), 2u);
      EXPECT_EQ(r.trajectories[0].size(), steps * 10 + 1u);
      if (std::string(planner) == "eets") {
        EXPECT_EQ(r.nogo_violations, 0) << "trial " << k;
        EXPECT_EQ(r.stops[static_cast<int>(StopReason::kNoFeasibleControl)], 0);
        EXPECT_GT(r.final_info, 20.0 * r.info_per_step.front()) << k;
        eets_info += r.final_info;
        nees.push_back(r.final_nees);
      } else {
        fixed_info += r.final_info;
      }
    }
  }
  EXPECT_GT(eets_info, 3.0 * fixed_info);
  // Final NEES of both targets ~ chi2(4) per trial if consistent: the sum
  // over the trials within the two-sided 95 % chi2(4 trials) bounds. The
  // missions' default EIF is statistically linearised; linearised once at
  // the estimate (the thesis' eq. 3.12), the 4 m prior let the first
  // close-range bearings leave some trials over-confident (NEES > 100 in 2
  // of 12 seeds; mean 12.8 for 4 dof over 100 missions, see README).
  double nees_sum = 0.0;
  for (double e : nees) nees_sum += e;
  const double dof = 4.0 * trials;
  EXPECT_GT(nees_sum, ChiSquareQuantile(0.025, dof)) << nees_sum / dof;
  EXPECT_LT(nees_sum, ChiSquareQuantile(0.975, dof)) << nees_sum / dof;
}

TEST(TargetMissionTest, BadOptionsAreErrors) {
  TargetScenario2d world;
  ASSERT_TRUE(MakeTargetScenario2d({}, 1, &world).ok());
  TargetMissionOptions options;
  options.planner = "nope";
  TargetMissionResult r;
  EXPECT_FALSE(RunTargetMission(world, options, &r).ok());
  options.planner = "eets";
  options.setup.eets.horizon = 0;
  EXPECT_FALSE(RunTargetMission(world, options, &r).ok());
  options.setup.eets.horizon = 3;
  options.eif_linearisation = static_cast<EifLinearisation>(7);
  const Status s = RunTargetMission(world, options, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("linearisation"), std::string::npos)
      << s.message();
}

// A joint search beyond EetsLimits is an error of the joint planner at its
// first plan; the decentralised planner, which searches each robot's own
// tree, still runs. 8 robots x 3 options to depth 3: (3^8)^3 = 2.8e11
// leaves.
TEST(TargetMissionTest, AJointSearchTooLargeIsAnErrorNotAHang) {
  TargetScenario2dOptions eight;
  eight.robots = 8;
  TargetScenario2d world;
  ASSERT_TRUE(MakeTargetScenario2d(eight, 1, &world).ok());
  TargetMissionOptions options;
  options.steps = 1;
  options.planner = "eets";
  TargetMissionResult r;
  const Status s = RunTargetMission(world, options, &r);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("eets: the search is too large: 6561 joint "
                             "controls per step over 3 levels make 2.82e+11 "
                             "leaves"),
            std::string::npos)
      << s.message();
  options.planner = "decentralised";
  EXPECT_TRUE(RunTargetMission(world, options, &r).ok());
}

// Worlds that cannot be drawn are errors, not endless rejection sampling:
// the central 15 m x 15 m of the 2D world holds about 6 targets 6 m apart.
TEST(TargetScenarioTest, WorldsThatDoNotFitAreErrors) {
  TargetScenario2dOptions o;
  TargetScenario2d world;
  o.targets = 6;
  EXPECT_TRUE(MakeTargetScenario2d(o, 1, &world).ok());
  EXPECT_EQ(world.targets.size(), 6u);
  o.targets = 16;
  Status s = MakeTargetScenario2d(o, 1, &world);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("2d world: no room for 16 targets 6 m apart in "
                             "the central 15 m square"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(world.targets.size(), 6u) << "a failed draw keeps the old world";
  o.targets = 2;
  o.robots = 0;
  EXPECT_FALSE(MakeTargetScenario2d(o, 1, &world).ok());
  TargetScenarioUavOptions u;
  TargetScenarioUav uav;
  u.targets = 16;  // 100 m apart in the central 300 m x 300 m
  s = MakeTargetScenarioUav(u, 1, &uav);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("uav world: no room for 16 targets"),
            std::string::npos)
      << s.message();
  u.targets = 3;
  u.min_start_distance_m = 1e4;  // no border point is that far from them
  s = MakeTargetScenarioUav(u, 1, &uav);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no start 10000 m from every target"),
            std::string::npos)
      << s.message();
}

// The UAV missions of the two tests below: D = 3, up to 3 horizon
// doublings, trial k seeded 900 + k.
TargetMissionOptions UavMissionOptions(const char* planner, int steps, int k) {
  TargetMissionOptions options;
  options.planner = planner;
  options.steps = steps;
  options.setup.eets.horizon = 3;
  options.setup.eets.max_doublings = 3;
  options.seed = 900 + k;
  return options;
}

// The UAV world of 3.8.2: the planner never flies into a no-go zone unless
// no feasible control existed, no UAV passes within the safety distance of a
// true target, the zones shrink as targets are observed, MPC beats the fixed
// bank, and the 3D EIF's over-confidence in these missions stays bounded
// (README: ANEES 1.6 per dof over 100 missions with the filter linearised
// where the planner looks, at the footprint centre, and detections alone;
// 0.96 on these 10 with the misses fused). This pins the thesis' EIF
// (linearised at the estimate); the missions' default, the statistically
// linearised EIF, is checked in the next test.
//
// Plans without a feasible control (a zone moved onto a UAV, or blocked both
// loiter circles): 11 of 500 here, 75 of 5000 over 100 missions
// (`splam targets --scenario uav --trials 100`). The bound is 2.5 %: before
// the escape fallback (target_planning.cc EscapeOptions) and the zones kept
// through misses (target_mission.cc) the 100 missions had 102 and true
// safety-distance violations 136, and fusing the misses without those two
// made it 172.
TEST(TargetMissionTest, UavScenarioLocalisesTargets) {
  const int trials = 10, steps = 50;
  double eets_info = 0, fixed_info = 0, nees_sum = 0, prior_info = 0;
  int shrank = 0, no_feasible = 0, plans = 0, true_violations = 0;
  for (int k = 0; k < trials; ++k) {
    TargetScenarioUav world;
    ASSERT_TRUE(MakeTargetScenarioUav({}, 40 + k, &world).ok());
    ASSERT_EQ(world.targets.size(), 3u);
    ASSERT_EQ(world.altitudes_m, (std::vector<double>{200.0, 250.0}));
    for (const char* planner : {"eets", "fixed"}) {
      TargetMissionOptions options = UavMissionOptions(planner, steps, k);
      options.eif_linearisation = EifLinearisation::kAtEstimate;
      TargetMissionResult r;
      const Status s = RunTargetMission(world, options, &r);
      ASSERT_TRUE(s.ok()) << s.message();
      ASSERT_EQ(r.final_means.size(), 3u);
      ASSERT_EQ(r.final_means[0].size(), 3);
      if (std::string(planner) == "eets") {
        const int stuck =
            r.stops[static_cast<int>(StopReason::kNoFeasibleControl)];
        EXPECT_TRUE(r.nogo_violations == 0 || stuck > 0) << "trial " << k;
        no_feasible += stuck;
        true_violations += r.true_nogo_violations;
        plans += r.plans;
        eets_info += r.final_info;
        prior_info += r.info_per_step.front();
        nees_sum += r.final_nees;
        for (size_t j = 0; j < 3; ++j) {
          shrank += r.last_nogo_radii[j] < 0.8 * r.first_nogo_radii[j];
          EXPECT_GE(r.last_nogo_radii[j], world.safety_distance_m);
        }
      } else {
        fixed_info += r.final_info;
      }
    }
  }
  EXPECT_LE(no_feasible, plans / 40);
  EXPECT_EQ(true_violations, 0);
  EXPECT_GT(eets_info, 2.0 * prior_info);
  EXPECT_GT(eets_info, 1.5 * fixed_info);
  EXPECT_GE(shrank, 2 * trials);  // of 3 * trials zones
  // NEES of 3 targets in 3D: 9 dof per trial if consistent.
  const double anees_per_dof = nees_sum / (9.0 * trials);
  EXPECT_GT(anees_per_dof,
            ChiSquareQuantile(0.005, 9.0 * trials) / (9.0 * trials));
  EXPECT_LT(anees_per_dof, 2.5) << "ANEES per dof " << anees_per_dof;
}

// The same missions with the UAV default, the statistically linearised EIF
// (solvers/eif.h): consistent, final NEES of 3 targets x 3D over 10 trials
// within the two-sided 95 % chi2(90) / 90 bounds (measured 0.853 per dof
// with the misses fused, 1.035 with detections alone; over 100 missions
// 0.931 and 1.155, the 97.5 % bound there being 1.09), and still well
// above the prior and the fixed bank. Its more cautious covariances make
// the no-go zones larger; plans without a feasible control are bounded as
// in the test above (11 of 500 with either EIF).
TEST(TargetMissionTest, UavScenarioStatisticalEifIsConsistent) {
  const int trials = 10, steps = 50;
  double eets_info = 0, fixed_info = 0, nees_sum = 0, prior_info = 0;
  int no_feasible = 0, plans = 0, true_violations = 0;
  for (int k = 0; k < trials; ++k) {
    TargetScenarioUav world;
    ASSERT_TRUE(MakeTargetScenarioUav({}, 40 + k, &world).ok());
    for (const char* planner : {"eets", "fixed"}) {
      const TargetMissionOptions options = UavMissionOptions(planner, steps, k);
      TargetMissionResult r;
      const Status s = RunTargetMission(world, options, &r);
      ASSERT_TRUE(s.ok()) << s.message();
      if (std::string(planner) == "eets") {
        no_feasible +=
            r.stops[static_cast<int>(StopReason::kNoFeasibleControl)];
        true_violations += r.true_nogo_violations;
        plans += r.plans;
        eets_info += r.final_info;
        prior_info += r.info_per_step.front();
        nees_sum += r.final_nees;
      } else {
        fixed_info += r.final_info;
      }
    }
  }
  const double dof = 9.0 * trials;
  const double anees_per_dof = nees_sum / dof;
  EXPECT_GT(anees_per_dof, ChiSquareQuantile(0.025, dof) / dof);
  EXPECT_LT(anees_per_dof, ChiSquareQuantile(0.975, dof) / dof)
      << "ANEES per dof " << anees_per_dof;
  EXPECT_GT(eets_info, 2.0 * prior_info);
  EXPECT_GT(eets_info, 1.5 * fixed_info);
  EXPECT_LE(no_feasible, plans / 40);
  EXPECT_EQ(true_violations, 0);
}

TEST(TargetMissionTest, UavScenarioNeedsOneAltitudePerUav) {
  TargetScenarioUav world;
  ASSERT_TRUE(MakeTargetScenarioUav({}, 1, &world).ok());
  world.altitudes_m.pop_back();
  TargetMissionOptions options;
  TargetMissionResult r;
  const Status s = RunTargetMission(world, options, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("altitudes"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace splam
