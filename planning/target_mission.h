// Receding-horizon (MPC) target localisation mission: at every step the
// planner chooses controls from the EIF's belief, the first control is
// applied to every robot, the simulated bearings (2D scenario) or camera
// measurements (UAV scenario) of the true targets are fused by the EIF
// (solvers/eif.h). Library target splam::planning_mission
// (it joins planning, solvers and datasets; the planner itself needs only
// factors).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "datasets/target_scenario.h"
#include "factors/status.h"
#include "planning/target_planning.h"
#include "solvers/eif.h"

namespace splam {

struct TargetMissionOptions {
  std::string planner = "eets";
  int steps = 30;
  int num_options = 3;
  TargetPlanningSetup setup;  ///< robots are filled from the scenario
  uint64_t seed = 1;          ///< measurement noise
  /// How the EIF linearises (solvers/eif.h); empty: kStatistical in both
  /// scenarios. Linearised at the estimate (the thesis' eq. 3.12) the filter
  /// was over-confident in the missions: in 2D from early close-range
  /// bearings under the 4 m prior (mean NEES 12.8 for 4 dof over 100
  /// missions), for UAVs at the camera's elevation cone at the footprint
  /// centre, where the planner puts the targets (README).
  std::optional<EifLinearisation> eif_linearisation;
  /// Fuse the misses (EIF ApplyMiss) where the scenario's sensor has a
  /// footprint that decides detection: the UAV camera. Ground robots' bearing
  /// sensors keep the thesis' detections-only filter whatever this says.
  bool negative_information = true;
  /// Planners run on the same belief at every step without driving the
  /// robots (Table 3-1 compares optimisers on identical problems): name and
  /// N_omega.
  std::vector<std::pair<std::string, int>> shadow_planners;
  /// Called after every step (step index, steps).
  std::function<void(int, int)> progress;
};

struct TargetMissionResult {
  /// Per robot, every executed sub-step pose (x, y, theta).
  std::vector<std::vector<Eigen::Vector3d>> trajectories;
  /// Per target, 2D (ground robots) or 3D (UAVs).
  std::vector<Eigen::VectorXd> final_means;
  std::vector<Eigen::MatrixXd> final_information;
  /// No-go radius per target at the first and the last plan (they differ
  /// when the zone depends on the uncertainty, as in the UAV scenario).
  std::vector<double> first_nogo_radii;
  std::vector<double> last_nogo_radii;
  /// min_j min eig(I_j) after each step (index 0 = the prior).
  std::vector<double> info_per_step;
  double final_info = 0.0;
  /// Sum over targets of the final NEES e^T I e (chi2 with dim J dof).
  double final_nees = 0.0;
  /// Misses fused (ApplyMiss changed the belief) and misses rejected as
  /// contradicting it (ApplyMiss's error; the belief is left as it was).
  int misses_fused = 0;
  int misses_rejected = 0;
  int plans = 0;
  double total_plan_ms = 0.0;
  int64_t total_predictions = 0;
  int64_t total_tree_nodes = 0;
  /// Executed sub-steps that entered the no-go zone the planner was given
  /// (should be 0 unless no feasible control existed).
  int nogo_violations = 0;
  /// Executed sub-steps within the no-go radius of a TRUE target (the
  /// planner only knows the estimate); UAVs: within the safety distance.
  int true_nogo_violations = 0;
  int stops[4] = {0, 0, 0, 0};  ///< count per StopReason
  /// Sum over plans of the driving planner's predicted objective after its
  /// horizon, and the same for each shadow planner on the same beliefs.
  double predicted_value_sum = 0.0;
  /// Sum over plans of the objective of the belief planned from (the gain
  /// of a plan is its predicted value minus this).
  double root_value_sum = 0.0;
  std::vector<double> shadow_value_sum;
  std::vector<double> shadow_ms_sum;
  std::vector<int64_t> shadow_predictions_sum;
  int refined_plans = 0;
  /// Sum over plans of (refined - eets) / |eets| predicted objective.
  double refine_relative_gain_sum = 0.0;
};

Status RunTargetMission(const TargetScenario2d& scenario,
                        const TargetMissionOptions& options,
                        TargetMissionResult* result);
/// The UAV scenario (3.8.2): the no-go zones are recomputed from the EIF's
/// covariance before every plan (TargetScenarioUav::NoGoRadius).
Status RunTargetMission(const TargetScenarioUav& scenario,
                        const TargetMissionOptions& options,
                        TargetMissionResult* result);

/// The planning setup for a scenario's robots (N_omega options each). The
/// UAV one also breaks ties of the objective by the information gained
/// (EetsOptions::break_ties_by_gain).
TargetPlanningSetup SetupForScenario(const TargetScenario2d& scenario,
                                     int num_options,
                                     TargetPlanningSetup base = {});
TargetPlanningSetup SetupForScenario(const TargetScenarioUav& scenario,
                                     int num_options,
                                     TargetPlanningSetup base = {});

}  // namespace splam
