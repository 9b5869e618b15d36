// Multi-robot bearing-only target localisation planning (thesis chapter 3):
// the EETS model of section 3.6 and the planners built on it.
//
// Robots: unicycles at constant speed, turn rate chosen from N_omega options
// evenly spaced in [-omega_max, omega_max], each control held for dt and
// integrated in `substeps` sub-steps of eq. 3.27 (factors/motion_model.h
// UnicycleStep). Sensor: bearing h = atan2 - theta (eq. 3.28,
// factors/bearing_factor.h ObserveBearing) with a field of view and a range.
// Prediction (Assumption I): target estimates stay where they are, and a
// target visible at the end of a unit step adds H^T H / sigma^2 to its
// information (eq. 3.23). No-go zones prune every branch that enters a disc
// (Fig 3-2). Objective: planning/objective.h (eq. 3.22 by default).
#pragma once

#include <ceres/jet.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "factors/angle.h"
#include "factors/bearing_factor.h"
#include "factors/motion_model.h"
#include "planning/eets.h"
#include "planning/objective.h"
#include "planning/planner.h"

namespace splam {

struct BearingRobotSpec {
  double speed_mps = 2.0;
  double max_turn_rate_radps = kPi / 6.0;
  double dt_s = 1.0;  ///< one planning step
  int substeps = 10;  ///< eq. 3.27 iterated this often per step
  double fov_half_angle_rad = kPi / 2.0;
  double max_range_m = 20.0;
  double bearing_sigma_rad = 0.03;
  int num_options = 3;  ///< N_omega

  /// Turn rate of control option k in [0, num_options).
  double TurnRate(int option) const {
    if (num_options == 1) return 0.0;
    return max_turn_rate_radps *
           (-1.0 + 2.0 * static_cast<double>(option) / (num_options - 1));
  }
  bool IsValid(std::string* error) const;
};

/// Scalar part of a double or a ceres::Jet.
inline double ScalarPart(double x) { return x; }
template <typename T, int N>
double ScalarPart(const ceres::Jet<T, N>& x) {
  return ScalarPart(x.a);
}

/// d h / d target of the bearing model, analytic (the planner's inner loop):
/// h = atan2(dy, dx) - theta  =>  dh/dp = (-dy, dx) / r^2. Checked against
/// autodiff of ObserveBearing in tests/planning/target_planning_test.
template <typename T>
Eigen::Matrix<T, 1, 2> BearingTargetJacobian(const Vector3<T>& pose,
                                             const Eigen::Vector2d& target) {
  const T dx = T(target(0)) - pose(0);
  const T dy = T(target(1)) - pose(1);
  const T r2 = dx * dx + dy * dy;
  return Eigen::Matrix<T, 1, 2>(-dy / r2, dx / r2);
}

/// True when the target lies within range and field of view of the robot.
template <typename T>
bool BearingTargetVisible(const BearingRobotSpec& spec, const Vector3<T>& pose,
                          const Eigen::Vector2d& target) {
  const double dx = target(0) - ScalarPart(pose(0));
  const double dy = target(1) - ScalarPart(pose(1));
  const double r = std::hypot(dx, dy);
  if (!(r > 1e-6) || r > spec.max_range_m) return false;
  const Eigen::Vector3d p(ScalarPart(pose(0)), ScalarPart(pose(1)),
                          ScalarPart(pose(2)));
  return std::abs(ObserveBearing<double>(p, target)) <= spec.fov_half_angle_rad;
}

/// One unit step of one robot under turn rate omega: moves `pose` through
/// spec.substeps sub-steps; returns false as soon as a sub-step enters a
/// no-go zone (distance below the radius and decreasing: a robot that starts
/// inside a zone, because the estimate moved, may only leave it). Adds each
/// visible target's predicted information (a, b, c) = upper triangle of
/// H^T H / sigma^2 into info[3j..3j+2] and its trace into *gained.
/// *min_clearance_m (optional) gets min over sub-steps and zones of
/// (distance - radius).
template <typename T>
bool PredictBearingStep(const BearingRobotSpec& spec, const T& omega,
                        const std::vector<Eigen::Vector2d>& targets,
                        const std::vector<NoGoZone>& zones, Vector3<T>* pose,
                        T* info, T* gained, T* min_clearance_m = nullptr) {
  using std::sqrt;
  const double dt = spec.dt_s / spec.substeps;
  bool feasible = true;
  for (int s = 0; s < spec.substeps; ++s) {
    const Vector3<T> previous = *pose;
    *pose = UnicycleStep<T>(*pose, T(spec.speed_mps), omega, dt);
    (*pose)(2) = WrapAngle((*pose)(2));
    for (const NoGoZone& zone : zones) {
      const T dx = (*pose)(0) - T(zone.center_m(0));
      const T dy = (*pose)(1) - T(zone.center_m(1));
      const T d = sqrt(dx * dx + dy * dy);
      if (min_clearance_m != nullptr) {
        const T clearance = d - T(zone.radius_m);
        if (ScalarPart(clearance) < ScalarPart(*min_clearance_m)) {
          *min_clearance_m = clearance;
        }
      }
      if (ScalarPart(d) < zone.radius_m) {
        const double d_prev =
            std::hypot(ScalarPart(previous(0)) - zone.center_m(0),
                       ScalarPart(previous(1)) - zone.center_m(1));
        if (ScalarPart(d) < d_prev) {
          feasible = false;
          if (min_clearance_m == nullptr) return false;
        }
      }
    }
  }
  const double inv_var =
      1.0 / (spec.bearing_sigma_rad * spec.bearing_sigma_rad);
  for (size_t j = 0; j < targets.size(); ++j) {
    if (!BearingTargetVisible(spec, *pose, targets[j])) continue;
    const Eigen::Matrix<T, 1, 2> H = BearingTargetJacobian(*pose, targets[j]);
    const T a = H(0) * H(0) * inv_var;
    const T b = H(0) * H(1) * inv_var;
    const T c = H(1) * H(1) * inv_var;
    info[3 * j] += a;
    info[3 * j + 1] += b;
    info[3 * j + 2] += c;
    *gained += a + c;
  }
  return feasible;
}

/// The objective (planning/objective.h) on targets' 2x2 information stored
/// as (a, b, c) = upper triangle columns; closed forms.
template <typename T>
T BearingTargetObjective(ObjectiveKind kind, const T* info, int num_targets) {
  using std::log;
  T value = T(ObjectiveIdentity(kind));
  for (int j = 0; j < num_targets; ++j) {
    const T& a = info[3 * j];
    const T& b = info[3 * j + 1];
    const T& c = info[3 * j + 2];
    const T det = a * c - b * b;
    switch (kind) {
      case ObjectiveKind::kMinEigenvalue: {
        const T m = SymmetricMinEigenvalue2(a, b, c);
        if (ScalarPart(m) < ScalarPart(value)) value = m;
        break;
      }
      case ObjectiveKind::kTrace:
        if (!(ScalarPart(det) > 0.0)) {
          return T(-std::numeric_limits<double>::infinity());
        }
        value -= (a + c) / det;
        break;
      case ObjectiveKind::kLogDet:
        if (!(ScalarPart(det) > 0.0)) {
          return T(-std::numeric_limits<double>::infinity());
        }
        value += log(det);
        break;
    }
  }
  return value;
}

/// The EETS model (see planning/eets.h for the concept).
class BearingTargetModel {
 public:
  static constexpr int kMaxTargets = 16;
  using Info = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxTargets>;
  struct AgentNode {
    Eigen::Vector3d pose = Eigen::Vector3d::Zero();
    Info info;  ///< information added by this node's control only
    double gained = 0.0;
  };
  struct JointNode {
    Info info;  ///< total information (prior + predicted)
    double gained = 0.0;
  };

  /// `robots[a]` moves from `poses[a]`; targets have means and prior
  /// information (2x2 SPD). At most kMaxTargets targets (CHECKed).
  BearingTargetModel(std::vector<BearingRobotSpec> robots,
                     std::vector<Eigen::Vector3d> poses,
                     std::vector<Eigen::Vector2d> target_means,
                     const std::vector<Eigen::Matrix2d>& target_information,
                     std::vector<NoGoZone> zones, ObjectiveKind objective);

  int num_agents() const { return static_cast<int>(robots_.size()); }
  int num_options(int agent) const { return robots_[agent].num_options; }
  int num_targets() const { return static_cast<int>(targets_.size()); }
  AgentNode RootAgent(int agent) const;
  JointNode RootJoint() const;
  bool PredictAgent(int agent, const AgentNode& parent, int option, int hold,
                    AgentNode* child) const;
  void Update(const JointNode& parent, const AgentNode* const* children,
              JointNode* child) const;
  double Value(const JointNode& node) const {
    return BearingTargetObjective(objective_, node.info.data(), num_targets());
  }
  double Gain(const JointNode& node) const { return node.gained; }

  const std::vector<BearingRobotSpec>& robots() const { return robots_; }
  const std::vector<Eigen::Vector3d>& poses() const { return poses_; }
  const std::vector<Eigen::Vector2d>& targets() const { return targets_; }
  const std::vector<NoGoZone>& zones() const { return zones_; }
  const Info& prior() const { return prior_; }
  ObjectiveKind objective() const { return objective_; }

 private:
  std::vector<BearingRobotSpec> robots_;
  std::vector<Eigen::Vector3d> poses_;
  std::vector<Eigen::Vector2d> targets_;
  std::vector<NoGoZone> zones_;
  Info prior_;
  ObjectiveKind objective_;
};

/// Follows a sequence ([step][agent] option, each held `hold` unit steps)
/// from the root; returns the final joint node, or false if infeasible.
bool SimulateOptions(const BearingTargetModel& model,
                     const std::vector<std::vector<int>>& options, int hold,
                     BearingTargetModel::JointNode* final_node);

/// Same with continuous turn rates ([unit step][agent], |omega| clamped to
/// the robot's maximum).
bool SimulateTurnRates(const BearingTargetModel& model,
                       const std::vector<std::vector<double>>& turn_rates,
                       BearingTargetModel::JointNode* final_node);

struct RefineOptions {
  int max_iterations = 40;
  /// Soft-min temperature as a fraction of the EETS value (the min over
  /// targets is not differentiable where two targets tie).
  double softmin_fraction = 0.02;
  /// Weight of the squared no-go penalty [1/m^2] relative to |EETS value|.
  double nogo_penalty = 100.0;
};

/// Continuous refinement (thesis 3.7.2, here L-BFGS on Ceres'
/// GradientProblem with omega = omega_max tanh(s), so |omega| < omega_max):
/// starts from `turn_rates` ([unit step][agent]) and replaces them when the
/// refined sequence is feasible and has a strictly larger exact objective.
/// Returns the exact objective of the sequence it leaves in `turn_rates`.
double RefineTurnRates(const BearingTargetModel& model,
                       const RefineOptions& options,
                       std::vector<std::vector<double>>* turn_rates,
                       int* iterations = nullptr);

struct TargetPlanningSetup {
  std::vector<BearingRobotSpec> robots;
  ObjectiveKind objective = ObjectiveKind::kMinEigenvalue;
  EetsOptions eets;
  RefineOptions refine;
  int fixed_option = -1;  ///< "fixed" planner; -1 = the last (max left turn)
  bool IsValid(std::string* error) const;
};

/// "eets", "eets+refine", "decentralised", "fixed".
const PlannerRegistry<TargetPlanningSetup>& TargetPlanners();

/// Builds the EETS model of a belief for the robots `agents` (all if empty).
Status MakeBearingTargetModel(const TargetPlanningSetup& setup,
                              const Belief& belief,
                              const PlanningConstraints& constraints,
                              const std::vector<int>& agents,
                              std::unique_ptr<BearingTargetModel>* model);

}  // namespace splam
