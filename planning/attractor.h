// The attractor of thesis 4.5: a virtual point feature placed at sensor range
// from the robot towards a reference point, used ONLY inside planning (an
// artificial copy of the belief; the estimator never sees it).
//
//   explore (eq. 4.19):   zeta_a = [zeta; lambda_a], P_a = diag(P, P_new),
//       P_new the covariance of a point feature initialised at lambda_a from
//       the current pose: G_x P_rr G_x^T + G_z Sigma G_z^T with the Jacobians
//       of factors/range_bearing_factor.h RangeBearingToWorld (autodiff);
//   improve localisation / improve map (eq. 4.20): zeta_a = zeta with the
//       selected feature's mean moved to lambda_a, P_a = P.
//
// "mpc+attractor" = ModeMachine + ExplorationGrid (on the estimated pose) +
// attractor + the plain MPC planner on the artificial belief; with the
// attractor disabled it hands the belief to the MPC planner unchanged.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "planning/mode_machine.h"
#include "planning/point_active_slam.h"

namespace splam {

struct AttractorOptions {
  bool enabled = true;
  /// Attractor distance from the robot; <= 0 = the sensor range (4.5.2).
  double distance_m = 0.0;
  ModeThresholds thresholds;
  /// Exploration grid spacing = factor * sensor range (4.5.3.3).
  double grid_spacing_factor = 0.5;
  /// false (thesis): a point is explored once within sensor range; true: only
  /// once inside the field of view too. The coverage metric of the loop uses
  /// the same rule.
  bool explored_needs_fov = false;
  /// Thesis L1130: "the attractor must lie in a location visible to the
  /// robot within the planning horizon". true: the attractor's bearing from
  /// the robot heading is clamped to the field of view (+-FOV half-angle, on
  /// the reference's side), and its range to the distance minus the
  /// horizon's travel (D * v * dt), so it is in view now and every branch
  /// that does not turn away keeps it in view; a reference behind the robot
  /// then turns it at the full rate instead of leaving the attractor out of
  /// every branch's sight. false: the literal placement, straight towards
  /// the reference at the distance. Clamping to FOV + k * omega_max * dt
  /// (k = 1, 2, 3 turn steps) was measured too and was slower (README).
  bool keep_reachable = true;
  /// An exploration point is removed from the planner's grid (on the
  /// estimated pose) only once it is within sensor range minus this many
  /// standard deviations of the robot position (sqrt of the 2x2 block's
  /// max eigenvalue), so a drifted estimate does not forget unexplored
  /// points. 0: the thesis' rule. The coverage metric (true pose) is not
  /// affected.
  double explored_margin_sigma = 2.0;
  /// Anchor phase: the first anchor_steps plans are plain MPC (no attractor,
  /// the mode machine not yet started). The start pose is the only absolute
  /// information. The first look already fixes the map's rotation about the
  /// start (ComputeStartRotation: 1/sqrt(3) deg with 3 features, and later
  /// looks barely narrow it), but the first features' ranges (sigma 0.2 m a
  /// look, against 1.2 cm of odometry noise a step) average down only while
  /// the robot stays, and the features found next are mapped from that
  /// better-known pose. Leaving at once for the first exploration point gives
  /// that up. 30 steps: trace/rows 0.0074 -> 0.0063 over seeds 1-30, every
  /// trial still complete (README).
  /// 0: the thesis (explore from the first step).
  int anchor_steps = 30;
  bool IsValid(std::string* error) const;
};

/// robot + distance * unit(reference - robot); the reference itself when it
/// coincides with the robot.
/// Removes the exploration points explored from `pose` by `options`' rule,
/// with the sensor range shortened by `margin_m` (>= 0).
int RemoveExplored(const AttractorOptions& options, const PointSensor& sensor,
                   const Eigen::Vector3d& pose, ExplorationGrid* grid,
                   double margin_m = 0.0);

Eigen::Vector2d PlaceAttractor(const Eigen::Vector3d& pose,
                               const Eigen::Vector2d& reference,
                               double distance_m);

/// As PlaceAttractor, with the bearing from the pose's heading clamped to
/// [-max_bearing_rad, max_bearing_rad] (AttractorOptions::keep_reachable);
/// max_bearing_rad >= pi gives PlaceAttractor.
Eigen::Vector2d PlaceReachableAttractor(const Eigen::Vector3d& pose,
                                        const Eigen::Vector2d& reference,
                                        double distance_m,
                                        double max_bearing_rad);

/// The artificial planning state of eq. 4.19 (explore, feature < 0) or 4.20
/// (improve modes, feature = the selected index). `real` is not modified.
Status BuildArtificialState(const SlamPrediction& real, ActiveMode mode,
                            const Eigen::Vector2d& attractor, int feature,
                            const PointSensor& sensor,
                            SlamPrediction* artificial);

class AttractorMpcPlanner : public Planner {
 public:
  AttractorMpcPlanner(ActiveSlamSetup setup, AttractorOptions options);
  std::string name() const override { return "mpc+attractor"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override;

  const ModeMachine& machine() const { return machine_; }
  const ExplorationGrid& grid() const { return grid_; }
  /// The attractor of the last plan (valid only if has_attractor()).
  bool has_attractor() const { return has_attractor_; }
  const Eigen::Vector2d& attractor() const { return attractor_; }
  /// The state the last plan was made on (real or artificial).
  const SlamPrediction& last_planning_state() const { return last_state_; }

 private:
  ActiveSlamSetup setup_;
  AttractorOptions options_;
  PointMpcPlanner mpc_;
  ModeMachine machine_;
  ExplorationGrid grid_;
  int step_ = 0;
  bool has_attractor_ = false;
  Eigen::Vector2d attractor_ = Eigen::Vector2d::Zero();
  SlamPrediction last_state_;
};

/// What the active-SLAM planners are created from by name.
struct ActivePlannerSetup {
  ActiveSlamSetup slam;
  AttractorOptions attractor;  ///< used by "mpc+attractor" only
};

/// "random", "fixed", "mpc", "mpc+attractor".
const PlannerRegistry<ActivePlannerSetup>& ActiveSlamPlanners();

}  // namespace splam
