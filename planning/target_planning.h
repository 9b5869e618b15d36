// Multi-robot bearing-only target localisation planning (thesis chapter 3):
// the EETS model of section 3.6 and the planners built on it.
//
// Two kinds of robot share the engine:
//  * ground robots (3.8.1): unicycles at constant speed, the control is the
//    turn rate in [-omega_max, omega_max]; sensor: bearing h = atan2 - theta
//    (eq. 3.28, factors/bearing_factor.h ObserveBearing) with a field of view
//    and a range; targets are 2D.
//  * UAVs (3.8.2): constant speed and altitude, the control is the bank angle
//    in [-psi_max, psi_max], yaw rate -g tan(psi)/v (eq. 3.29-3.34, see
//    factors/uav_camera.h); sensor: the downward camera of eq. 3.35-3.36
//    (azimuth + elevation, footprint shifted by roll and pitch); targets are
//    3D (x, y, z) with 3x3 information.
// N_omega control options evenly spaced over the range, each held for dt and
// integrated in `substeps` sub-steps of eq. 3.27 (factors/motion_model.h
// UnicycleStep). Prediction (Assumption I): target estimates stay where they
// are, and a target visible at the end of a unit step adds H^T H / sigma^2 to
// its information (eq. 3.23). No-go zones prune every branch that enters a
// disc / vertical cylinder (Fig 3-2). Objective: planning/objective.h
// (eq. 3.22 by default). Information of a target is stored packed: the upper
// triangle row by row, (xx, xy, yy) in 2D, (xx, xy, xz, yy, yz, zz) in 3D.
#pragma once

#include <ceres/jet.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "factors/angle.h"
#include "factors/bearing_factor.h"
#include "factors/motion_model.h"
#include "factors/uav_camera.h"
#include "planning/eets.h"
#include "planning/objective.h"
#include "planning/planner.h"

namespace splam {

enum class TargetRobotKind { kGround, kUav };

struct BearingRobotSpec {
  TargetRobotKind kind = TargetRobotKind::kGround;
  double speed_mps = 2.0;
  double max_turn_rate_radps = kPi / 6.0;  ///< ground robots: |omega|
  double dt_s = 1.0;                       ///< one planning step
  int substeps = 10;  ///< eq. 3.27 iterated this often per step
  double fov_half_angle_rad = kPi / 2.0;
  double max_range_m = 20.0;  ///< ground robots only
  double bearing_sigma_rad = 0.03;
  int num_options = 3;  ///< N_omega
  // UAVs (3.8.2).
  double max_bank_rad = kPi / 6.0;  ///< |roll|
  double altitude_m = 200.0;
  double pitch_rad = 0.0;  ///< constant (level flight)
  /// A UAV cannot stop: a step is also infeasible if it ends where neither
  /// max-bank loiter circle is clear of the no-go zones (unless it started
  /// so and improves), so some feasible continuation always exists.
  bool require_loiter_circle = true;

  /// Radius [m] of the turn at max bank (UAV), v^2 / (g tan(max bank)).
  double LoiterRadius() const {
    return speed_mps * speed_mps / (kGravityMps2 * std::tan(max_bank_rad));
  }

  /// 2 (x, y) for ground robots, 3 (x, y, z) for UAVs.
  int TargetDim() const { return kind == TargetRobotKind::kUav ? 3 : 2; }
  /// Bound of the control: max turn rate, or max bank angle for UAVs.
  double MaxControl() const {
    return kind == TargetRobotKind::kUav ? max_bank_rad : max_turn_rate_radps;
  }
  /// Control of option k in [0, num_options): turn rate or bank angle.
  double Control(int option) const {
    if (num_options == 1) return 0.0;
    return MaxControl() *
           (-1.0 + 2.0 * static_cast<double>(option) / (num_options - 1));
  }
  /// Yaw rate [rad/s] under `control`.
  template <typename T>
  T TurnRate(const T& control) const {
    return kind == TargetRobotKind::kUav
               ? CoordinatedTurnRate<T>(control, speed_mps)
               : control;
  }
  bool IsValid(std::string* error) const;
};

/// Entries of a packed dim x dim symmetric matrix, and the index of (r, c).
constexpr int PackedSize(int dim) { return dim * (dim + 1) / 2; }
constexpr int PackedIndex(int dim, int r, int c) {
  return r <= c ? r * dim - r * (r - 1) / 2 + (c - r)
                : c * dim - c * (c - 1) / 2 + (r - c);
}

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

/// Adds H^T H * w (H: rows x dim, row-major upper triangle) into `packed`
/// and its trace into *gained.
template <typename T, int Rows, int Dim>
void AddPackedInformation(const Eigen::Matrix<T, Rows, Dim>& H, double w,
                          T* packed, T* gained) {
  int k = 0;
  for (int r = 0; r < Dim; ++r) {
    for (int c = r; c < Dim; ++c, ++k) {
      const T v = H.col(r).dot(H.col(c)) * w;
      packed[k] += v;
      if (r == c) *gained += v;
    }
  }
}

/// The information one sensor reading at `pose` (after a step under
/// `control`) predicts for each visible target: adds it into
/// info[P j .. P j + P - 1] (P = PackedSize(spec.TargetDim())).
template <typename T>
void PredictBearingObservations(const BearingRobotSpec& spec, const T& control,
                                const Vector3<T>& pose,
                                const std::vector<Eigen::Vector3d>& targets,
                                T* info, T* gained) {
  const double inv_var =
      1.0 / (spec.bearing_sigma_rad * spec.bearing_sigma_rad);
  if (spec.kind == TargetRobotKind::kGround) {
    for (size_t j = 0; j < targets.size(); ++j) {
      const Eigen::Vector2d t = targets[j].head<2>();
      if (!BearingTargetVisible(spec, pose, t)) continue;
      AddPackedInformation<T, 1, 2>(BearingTargetJacobian(pose, t), inv_var,
                                    info + 3 * j, gained);
    }
    return;
  }
  const Vector6<T> uav =
      UavState<T>(pose, T(spec.altitude_m), control, T(spec.pitch_rad));
  Vector6<double> uav_d;
  for (int k = 0; k < 6; ++k) uav_d(k) = ScalarPart(uav(k));
  for (size_t j = 0; j < targets.size(); ++j) {
    if (!UavCameraSees(uav_d, targets[j], spec.fov_half_angle_rad)) continue;
    const Eigen::Matrix<T, 2, 3> H =
        UavCameraTargetJacobian<T>(uav, targets[j].cast<T>());
    // Directly below the UAV or at the footprint centre the model is
    // singular (a no-go zone keeps the planner away from the former).
    if (!std::isfinite(ScalarPart(H.squaredNorm()))) continue;
    AddPackedInformation<T, 2, 3>(H, inv_var, info + 6 * j, gained);
  }
}

/// One unit step of one robot under `control` (turn rate, or bank angle for
/// UAVs): moves `pose` through spec.substeps sub-steps; returns false as soon
/// as a sub-step enters a no-go zone (horizontal distance below the radius
/// and decreasing: a robot that starts inside a zone, because the estimate
/// moved or the zone grew, may only leave it), and for UAVs when the step
/// ends without a clear loiter circle (see require_loiter_circle). Adds each
/// visible target's predicted information (packed H^T H / sigma^2) into info
/// and its trace into *gained. *min_clearance_m (optional) gets min over
/// sub-steps and zones of (distance - radius). Clearance [m] of the better of
/// the two max-bank loiter circles through `pose` from the no-go zones: max
/// over left/right of min over zones of (centre distance - loiter radius - zone
/// radius); +inf without zones.
inline double LoiterClearance(const BearingRobotSpec& spec,
                              const Eigen::Vector3d& pose,
                              const std::vector<NoGoZone>& zones) {
  const double r = spec.LoiterRadius();
  const Eigen::Vector2d left(-std::sin(pose(2)), std::cos(pose(2)));
  double best = -std::numeric_limits<double>::infinity();
  for (double side : {1.0, -1.0}) {
    const Eigen::Vector2d c = pose.head<2>() + side * r * left;
    double clearance = std::numeric_limits<double>::infinity();
    for (const NoGoZone& z : zones) {
      clearance = std::min(clearance, (c - z.center_m).norm() - r - z.radius_m);
    }
    best = std::max(best, clearance);
  }
  return best;
}

template <typename T>
bool PredictBearingStep(const BearingRobotSpec& spec, const T& control,
                        const std::vector<Eigen::Vector3d>& targets,
                        const std::vector<NoGoZone>& zones, Vector3<T>* pose,
                        T* info, T* gained, T* min_clearance_m = nullptr) {
  using std::sqrt;
  const double dt = spec.dt_s / spec.substeps;
  const T omega = spec.TurnRate(control);
  bool feasible = true;
  const bool loiter = spec.kind == TargetRobotKind::kUav &&
                      spec.require_loiter_circle && !zones.empty();
  auto scalar_pose = [](const Vector3<T>& p) {
    return Eigen::Vector3d(ScalarPart(p(0)), ScalarPart(p(1)),
                           ScalarPart(p(2)));
  };
  const double loiter_before =
      loiter ? LoiterClearance(spec, scalar_pose(*pose), zones) : 0.0;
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
  if (loiter) {
    const double after = LoiterClearance(spec, scalar_pose(*pose), zones);
    if (after < 0.0 && after < loiter_before) {
      feasible = false;
      if (min_clearance_m == nullptr) return false;
    }
  }
  PredictBearingObservations(spec, control, *pose, targets, info, gained);
  return feasible;
}

/// Smallest eigenvalue of the symmetric 3x3 packed (xx, xy, xz, yy, yz, zz),
/// closed form (trigonometric method); works on ceres::Jet.
template <typename T>
T SymmetricMinEigenvalue3(const T* m) {
  using std::acos;
  using std::cos;
  using std::sqrt;
  const T &a = m[0], &b = m[1], &c = m[2], &d = m[3], &e = m[4], &f = m[5];
  const T q = (a + d + f) / T(3);
  const T p1 = b * b + c * c + e * e;
  const T p2 =
      (a - q) * (a - q) + (d - q) * (d - q) + (f - q) * (f - q) + T(2) * p1;
  if (!(ScalarPart(p2) > 1e-30 * ScalarPart(q * q))) return q;
  const T p = sqrt(p2 / T(6));
  const T ba = (a - q) / p, bd = (d - q) / p, bf = (f - q) / p;
  const T bb = b / p, bc = c / p, be = e / p;
  const T r = (ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) +
               bc * (bb * be - bd * bc)) /
              T(2);
  // |r| = 1 is a repeated eigenvalue, where acos' derivative is infinite;
  // the eigenvalue itself is continuous there (the gradient is then zero).
  const T phi = ScalarPart(r) >= 1.0    ? T(0)
                : ScalarPart(r) <= -1.0 ? T(kPi / 3.0)
                                        : acos(r) / T(3);
  return q + T(2) * p * cos(phi + T(2.0 * kPi / 3.0));
}

/// The objective (planning/objective.h) on targets' information stored
/// packed (dim 2: a, b, c; dim 3: six entries); closed forms.
template <typename T>
T BearingTargetObjective(ObjectiveKind kind, const T* info, int num_targets,
                         int dim = 2) {
  using std::log;
  T value = T(ObjectiveIdentity(kind));
  const int n = PackedSize(dim);
  for (int j = 0; j < num_targets; ++j) {
    const T* m = info + n * j;
    T det, minor_sum, min_eig;
    if (dim == 2) {
      det = m[0] * m[2] - m[1] * m[1];
      minor_sum = m[0] + m[2];  // trace of the adjugate
    } else {
      det = m[0] * (m[3] * m[5] - m[4] * m[4]) -
            m[1] * (m[1] * m[5] - m[4] * m[2]) +
            m[2] * (m[1] * m[4] - m[3] * m[2]);
      minor_sum = (m[3] * m[5] - m[4] * m[4]) + (m[0] * m[5] - m[2] * m[2]) +
                  (m[0] * m[3] - m[1] * m[1]);
    }
    switch (kind) {
      case ObjectiveKind::kMinEigenvalue:
        min_eig = dim == 2 ? SymmetricMinEigenvalue2(m[0], m[1], m[2])
                           : SymmetricMinEigenvalue3(m);
        if (ScalarPart(min_eig) < ScalarPart(value)) value = min_eig;
        break;
      case ObjectiveKind::kTrace:
        if (!(ScalarPart(det) > 0.0)) {
          return T(-std::numeric_limits<double>::infinity());
        }
        value -= minor_sum / det;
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
  /// Column j: target j's packed information (3 or 6 rows).
  using Info =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, kMaxTargets>;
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
  /// information (SPD, of the robots' TargetDim(), which all robots share).
  /// At most kMaxTargets targets (CHECKed).
  BearingTargetModel(std::vector<BearingRobotSpec> robots,
                     std::vector<Eigen::Vector3d> poses,
                     const std::vector<Eigen::VectorXd>& target_means,
                     const std::vector<Eigen::MatrixXd>& target_information,
                     std::vector<NoGoZone> zones, ObjectiveKind objective);
  /// The same from fixed-size means and information (Vector2d, Matrix2d...).
  template <class Mean, class Information>
  BearingTargetModel(std::vector<BearingRobotSpec> robots,
                     std::vector<Eigen::Vector3d> poses,
                     const std::vector<Mean>& target_means,
                     const std::vector<Information>& target_information,
                     std::vector<NoGoZone> zones, ObjectiveKind objective)
      : BearingTargetModel(
            std::move(robots), std::move(poses),
            std::vector<Eigen::VectorXd>(target_means.begin(),
                                         target_means.end()),
            std::vector<Eigen::MatrixXd>(target_information.begin(),
                                         target_information.end()),
            std::move(zones), objective) {}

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
    return BearingTargetObjective(objective_, node.info.data(), num_targets(),
                                  target_dim_);
  }
  double Gain(const JointNode& node) const { return node.gained; }

  const std::vector<BearingRobotSpec>& robots() const { return robots_; }
  const std::vector<Eigen::Vector3d>& poses() const { return poses_; }
  /// Target means; z = 0 for 2D targets.
  const std::vector<Eigen::Vector3d>& targets() const { return targets_; }
  int target_dim() const { return target_dim_; }
  const std::vector<NoGoZone>& zones() const { return zones_; }
  const Info& prior() const { return prior_; }
  ObjectiveKind objective() const { return objective_; }

 private:
  std::vector<BearingRobotSpec> robots_;
  std::vector<Eigen::Vector3d> poses_;
  std::vector<Eigen::Vector3d> targets_;
  int target_dim_ = 2;
  std::vector<NoGoZone> zones_;
  Info prior_;
  ObjectiveKind objective_;
};

/// Follows a sequence ([step][agent] option, each held `hold` unit steps)
/// from the root; returns the final joint node, or false if infeasible.
bool SimulateOptions(const BearingTargetModel& model,
                     const std::vector<std::vector<int>>& options, int hold,
                     BearingTargetModel::JointNode* final_node);

/// Same with continuous controls ([unit step][agent]: turn rates, or bank
/// angles for UAVs), each clamped to the robot's MaxControl(). Adds the
/// agent-step predictions made to *predictions when it is not null.
bool SimulateControls(const BearingTargetModel& model,
                      const std::vector<std::vector<double>>& controls,
                      BearingTargetModel::JointNode* final_node,
                      int64_t* predictions = nullptr);

struct RefineOptions {
  int max_iterations = 40;
  /// Soft-min temperature as a fraction of the EETS value (the min over
  /// targets is not differentiable where two targets tie).
  double softmin_fraction = 0.02;
  /// Weight of the squared no-go penalty [1/m^2] relative to |EETS value|.
  double nogo_penalty = 100.0;
};

/// Continuous refinement (thesis 3.7.2, here L-BFGS on Ceres'
/// GradientProblem with u = u_max tanh(s), so |u| < u_max, u the turn rate
/// or, for UAVs, the bank angle):
/// starts from `controls` ([unit step][agent]) and replaces them when the
/// refined sequence is feasible and has a strictly larger exact objective.
/// Returns the exact objective of the sequence it leaves in `controls`.
/// *predictions (if not null): the agent-step predictions it made (each
/// cost evaluation predicts every agent's every unit step; so does each
/// check of a sequence).
double RefineControls(const BearingTargetModel& model,
                      const RefineOptions& options,
                      std::vector<std::vector<double>>* controls,
                      int* iterations = nullptr,
                      int64_t* predictions = nullptr);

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
