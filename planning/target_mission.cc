#include "planning/target_mission.h"

#include <Eigen/LU>
#include <algorithm>
#include <memory>
#include <random>
#include <utility>

#include "factors/motion_model.h"
#include "factors/uav_camera.h"
#include "solvers/eif.h"

namespace splam {

namespace {

// The fields both scenarios share.
template <class Scenario>
BearingRobotSpec CommonSpec(const Scenario& scenario, int num_options) {
  BearingRobotSpec spec;
  spec.speed_mps = scenario.speed_mps;
  spec.dt_s = scenario.dt_s;
  spec.substeps = scenario.substeps;
  spec.fov_half_angle_rad = scenario.fov_half_angle_rad;
  spec.bearing_sigma_rad = scenario.bearing_sigma_rad;
  spec.num_options = num_options;
  return spec;
}

}  // namespace

TargetPlanningSetup SetupForScenario(const TargetScenario2d& scenario,
                                     int num_options,
                                     TargetPlanningSetup base) {
  BearingRobotSpec spec = CommonSpec(scenario, num_options);
  spec.max_turn_rate_radps = scenario.max_turn_rate_radps;
  spec.max_range_m = scenario.max_range_m;
  base.robots.assign(scenario.robot_start.size(), spec);
  return base;
}

TargetPlanningSetup SetupForScenario(const TargetScenarioUav& scenario,
                                     int num_options,
                                     TargetPlanningSetup base) {
  BearingRobotSpec spec = CommonSpec(scenario, num_options);
  spec.kind = TargetRobotKind::kUav;
  spec.max_bank_rad = scenario.max_bank_rad;
  spec.pitch_rad = scenario.pitch_rad;
  // Three targets far apart and a 54-67 m footprint: the min over targets
  // is often flat over the whole tree (eets.h break_ties_by_gain).
  base.eets.break_ties_by_gain = true;
  base.robots.clear();
  for (size_t a = 0; a < scenario.robot_start.size(); ++a) {
    spec.altitude_m =
        a < scenario.altitudes_m.size() ? scenario.altitudes_m[a] : 0.0;
    base.robots.push_back(spec);
  }
  return base;
}

namespace {

// What the two scenarios do differently; the mission loop is shared.
struct GroundMission {
  using Scenario = TargetScenario2d;
  using Eif = TargetEif;
  using Observation = BearingObservation;
  // Statistical, not the thesis' eq. 3.12 (kAtEstimate): with the 4 m prior
  // an early close-range bearing linearised at the estimate left 100 missions
  // at mean NEES 12.8 for 4 dof; statistically linearised 3.90 (README).
  static constexpr EifLinearisation kEif = EifLinearisation::kStatistical;
  static double NoGoRadius(const Scenario& s, const Eif&, int) {
    return s.nogo_radius_m;
  }
  static double TrueNoGoRadius(const Scenario& s) { return s.nogo_radius_m; }
  static bool Observe(const Scenario& s, int /*robot*/,
                      const Eigen::Vector3d& pose, double /*control*/, int j,
                      std::mt19937_64* rng, Observation* o) {
    double z;
    if (!SimulateBearing(pose, s.targets[j], s.fov_half_angle_rad,
                         s.max_range_m, s.bearing_sigma_rad, rng, &z)) {
      return false;
    }
    *o = {j, pose, z, s.bearing_sigma_rad};
    return true;
  }
  static constexpr bool kNegativeInformation = false;
  static bool WouldSee(const Scenario&, int, const Eigen::Vector3d&, double,
                       const Eigen::Vector2d&) {
    return false;
  }
};

struct UavMission {
  using Scenario = TargetScenarioUav;
  using Eif = UavTargetEif;
  using Observation = CameraObservation;
  static constexpr EifLinearisation kEif = EifLinearisation::kStatistical;
  static double NoGoRadius(const Scenario& s, const Eif& eif, int j) {
    return s.NoGoRadius(eif.Covariance(j));
  }
  static double TrueNoGoRadius(const Scenario& s) {
    return s.safety_distance_m;
  }
  static bool Observe(const Scenario& s, int robot, const Eigen::Vector3d& pose,
                      double bank, int j, std::mt19937_64* rng,
                      Observation* o) {
    const Vector6<double> uav =
        UavState<double>(pose, s.altitudes_m[robot], bank, s.pitch_rad);
    Eigen::Vector2d z;
    if (!SimulateUavCamera(uav, s.targets[j], s.fov_half_angle_rad,
                           s.bearing_sigma_rad, rng, &z)) {
      return false;
    }
    o->target = j;
    o->sensor_state = uav;
    o->z = z;
    o->sigma_rad = s.bearing_sigma_rad;
    return true;
  }
  static constexpr bool kNegativeInformation = true;
  /// Would the camera of `robot` at `pose` and bank angle have seen a target
  /// at x (ApplyMiss's detection model: the simulator's, without noise)?
  static bool WouldSee(const Scenario& s, int robot,
                       const Eigen::Vector3d& pose, double bank,
                       const Eigen::Vector3d& x) {
    const Vector6<double> uav =
        UavState<double>(pose, s.altitudes_m[robot], bank, s.pitch_rad);
    return UavCameraSees(uav, x, s.fov_half_angle_rad);
  }
};

template <class Mission>
Status RunMission(const typename Mission::Scenario& scenario,
                  const TargetMissionOptions& options,
                  TargetMissionResult* result) {
  const TargetPlanningSetup setup =
      SetupForScenario(scenario, options.num_options, options.setup);
  std::string error;
  if (!setup.IsValid(&error)) return Status::Error(error);
  if (options.steps < 0) return Status::Error("steps must be >= 0");
  std::unique_ptr<Planner> planner;
  Status status = TargetPlanners().Create(options.planner, setup, &planner);
  if (!status.ok()) return status;

  std::vector<std::unique_ptr<Planner>> shadows;
  for (const auto& [name, num_options] : options.shadow_planners) {
    const TargetPlanningSetup shadow_setup =
        SetupForScenario(scenario, num_options, options.setup);
    if (!shadow_setup.IsValid(&error)) return Status::Error(error);
    shadows.emplace_back();
    status = TargetPlanners().Create(name, shadow_setup, &shadows.back());
    if (!status.ok()) return status;
  }
  EifOptions eif_options;
  eif_options.linearisation = options.eif_linearisation.value_or(Mission::kEif);
  if (!eif_options.IsValid(&error)) return Status::Error(error);
  typename Mission::Eif eif(eif_options);
  for (size_t j = 0; j < scenario.targets.size(); ++j) {
    int id;
    status = eif.AddTarget(scenario.prior_means[j],
                           scenario.prior_covariances[j].inverse(), &id);
    if (!status.ok()) {
      return Status::Error("target " + std::to_string(j) + ": " +
                           status.message());
    }
  }
  TargetMissionResult r;
  r.shadow_value_sum.assign(shadows.size(), 0.0);
  r.shadow_ms_sum.assign(shadows.size(), 0.0);
  r.shadow_predictions_sum.assign(shadows.size(), 0);
  std::vector<Eigen::Vector3d> poses = scenario.robot_start;
  r.trajectories.resize(poses.size());
  for (size_t a = 0; a < poses.size(); ++a) r.trajectories[a] = {poses[a]};
  auto info_now = [&eif] {
    std::vector<Eigen::MatrixXd> blocks;
    for (int j = 0; j < eif.num_targets(); ++j) {
      blocks.push_back(eif.information(j));
    }
    return EvaluateObjective(ObjectiveKind::kMinEigenvalue, blocks);
  };
  r.info_per_step.push_back(info_now());
  std::mt19937_64 rng(options.seed);
  const double dt = scenario.dt_s / scenario.substeps;
  // One no-go zone per target, rebuilt from its belief before every plan
  // unless the target's only news since the last plan were misses. A miss
  // removes the camera's footprint from where the target may be, so the zone
  // that covered the belief before it still covers what is left, whereas the
  // moment-matched Gaussian of a belief with a hole in it is wider and its
  // mean jumps away from the hole: rebuilt zones jumped onto the UAVs, and
  // plans with no feasible control rose by 70 % (README, UAV scenario).
  std::vector<NoGoZone> zones(eif.num_targets());
  std::vector<char> keep_zone(eif.num_targets(), 0);
  std::vector<char> detected(eif.num_targets(), 0);
  for (int step = 0; step < options.steps; ++step) {
    Belief belief;
    PlanningConstraints constraints;
    for (const Eigen::Vector3d& p : poses) belief.agent_states.push_back(p);
    for (int j = 0; j < eif.num_targets(); ++j) {
      belief.feature_means.push_back(eif.mean(j));
      belief.feature_information.push_back(eif.information(j));
      if (!keep_zone[j]) {
        zones[j] = {eif.mean(j).template head<2>(),
                    Mission::NoGoRadius(scenario, eif, j)};
      }
      keep_zone[j] = 0;
      constraints.no_go.push_back(zones[j]);
    }
    if (step == 0 || step + 1 == options.steps) {
      std::vector<double>& radii =
          step == 0 ? r.first_nogo_radii : r.last_nogo_radii;
      radii.clear();
      for (const NoGoZone& z : constraints.no_go) radii.push_back(z.radius_m);
    }
    PlanResult plan;
    status = planner->Plan(belief, constraints, &plan);
    if (!status.ok()) {
      return Status::Error("step " + std::to_string(step) + ": " +
                           status.message());
    }
    ++r.plans;
    r.predicted_value_sum += plan.summary.best_value;
    r.root_value_sum += plan.summary.root_value;
    for (size_t k = 0; k < shadows.size(); ++k) {
      PlanResult shadow;
      status = shadows[k]->Plan(belief, constraints, &shadow);
      if (!status.ok()) return status;
      r.shadow_value_sum[k] += shadow.summary.best_value;
      r.shadow_ms_sum[k] += shadow.summary.plan_ms;
      r.shadow_predictions_sum[k] += shadow.summary.predictions;
    }
    r.total_plan_ms += plan.summary.plan_ms;
    r.total_predictions += plan.summary.predictions;
    r.total_tree_nodes += plan.summary.tree_nodes;
    ++r.stops[static_cast<int>(plan.summary.stop_reason)];
    if (std::isfinite(plan.summary.eets_value) && plan.summary.refined) {
      ++r.refined_plans;
      r.refine_relative_gain_sum +=
          (plan.summary.best_value - plan.summary.eets_value) /
          std::max(std::abs(plan.summary.eets_value), 1e-12);
    }
    std::vector<typename Mission::Observation> observations;
    std::fill(detected.begin(), detected.end(), 0);
    struct Miss {
      int target;
      int robot;
      Eigen::Vector3d pose;
      double bank;
    };
    std::vector<Miss> misses;
    for (size_t a = 0; a < poses.size(); ++a) {
      const double control = plan.controls[a](1);
      const double omega = setup.robots[a].TurnRate(control);
      for (int s = 0; s < scenario.substeps; ++s) {
        const Eigen::Vector3d previous = poses[a];
        poses[a] =
            UnicycleStep<double>(poses[a], scenario.speed_mps, omega, dt);
        poses[a](2) = WrapAngle(poses[a](2));
        r.trajectories[a].push_back(poses[a]);
        for (const NoGoZone& z : constraints.no_go) {
          const double d = (poses[a].head<2>() - z.center_m).norm();
          const double d_prev = (previous.head<2>() - z.center_m).norm();
          if (d < z.radius_m && d < d_prev) ++r.nogo_violations;
        }
        for (const auto& t : scenario.targets) {
          if ((poses[a].head<2>() - t.template head<2>()).norm() <
              Mission::TrueNoGoRadius(scenario)) {
            ++r.true_nogo_violations;
          }
        }
      }
      for (size_t j = 0; j < scenario.targets.size(); ++j) {
        typename Mission::Observation o;
        if (Mission::Observe(scenario, static_cast<int>(a), poses[a], control,
                             static_cast<int>(j), &rng, &o)) {
          observations.push_back(o);
          detected[j] = 1;
        } else {
          misses.push_back(
              {static_cast<int>(j), static_cast<int>(a), poses[a], control});
        }
      }
    }
    status = eif.Update(observations);
    if (!status.ok()) {
      return Status::Error("step " + std::to_string(step) +
                           ": EIF update: " + status.message());
    }
    if (Mission::kNegativeInformation && options.negative_information) {
      for (const Miss& m : misses) {
        const typename Mission::Eif::Vector before = eif.mean(m.target);
        const Status miss = eif.ApplyMiss(
            // Kept by the EIF for up to 32 views: copies (and the scenario).
            m.target, [&scenario, m](const typename Mission::Eif::Vector& x) {
              return Mission::WouldSee(scenario, m.robot, m.pose, m.bank, x);
            });
        if (!miss.ok()) {
          ++r.misses_rejected;
        } else if (eif.mean(m.target) != before) {
          ++r.misses_fused;
          if (!detected[m.target]) keep_zone[m.target] = 1;
        }
      }
    }
    r.info_per_step.push_back(info_now());
    if (options.progress) options.progress(step + 1, options.steps);
  }
  r.final_info = r.info_per_step.back();
  for (int j = 0; j < eif.num_targets(); ++j) {
    r.final_means.push_back(eif.mean(j));
    r.final_information.push_back(eif.information(j));
    const typename Mission::Eif::Vector e = eif.mean(j) - scenario.targets[j];
    r.final_nees += e.dot(eif.information(j) * e);
  }
  *result = std::move(r);
  return Status::Ok();
}

}  // namespace

Status RunTargetMission(const TargetScenario2d& scenario,
                        const TargetMissionOptions& options,
                        TargetMissionResult* result) {
  return RunMission<GroundMission>(scenario, options, result);
}

Status RunTargetMission(const TargetScenarioUav& scenario,
                        const TargetMissionOptions& options,
                        TargetMissionResult* result) {
  if (scenario.altitudes_m.size() != scenario.robot_start.size()) {
    return Status::Error(
        "UAV scenario: " + std::to_string(scenario.altitudes_m.size()) +
        " altitudes for " + std::to_string(scenario.robot_start.size()) +
        " UAVs");
  }
  return RunMission<UavMission>(scenario, options, result);
}

}  // namespace splam
