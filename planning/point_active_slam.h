// Point-feature active SLAM (thesis chapter 4): the EETS engine instantiated
// over the EKF's D-step covariance prediction.
//
// Belief: the EKF state zeta = [x, y, theta, f_1, ..., f_J] and its covariance
// P (Belief::agent_states[0] = pose, feature_means = f_j,
// joint_covariance = P). Under Assumption I (the features predicted visible
// from the predicted mean are exactly the ones observed, no new features, the
// no-go zones stay fixed) and Assumption II (zero innovations, so the mean
// follows the noise-free motion and is never corrected), one step of a
// candidate control is (eq. 4.16-4.17)
//   P^- = Gamma P Gamma^T + Y P_w Y^T (+ q I dt while moving, as the EKF)
//   H   = d h / d zeta at zeta^-        (range-bearing h of every visible f_j)
//   P   = P^- - K S K^T,  S = H P^- H^T + Sigma,  K = P^- H^T S^-1
// with Gamma, Y the Jacobians of factors/motion_model.h UnicycleStep and H
// from factors/range_bearing_factor.h ObserveRangeBearing by autodiff (the
// same two functions the EKF of solvers/ekf.h uses). The objective is
// trace(P_{i+D}) / rows, minimised (EETS Value = minus it).
//
// Constraints: a candidate step is infeasible when the predicted position
// enters a no-go zone (0.3 m around every estimated feature, passed in
// PlanningConstraints) or leaves the world box. When nothing is feasible the
// robot stops and turns on the spot (4.6.4, PlanSummary::stop_reason
// kNoFeasibleControl), or, when its estimated position already violates a
// constraint, drives out of it (FallbackControl).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "factors/motion_model.h"
#include "factors/status.h"
#include "planning/eets.h"
#include "planning/planner.h"

namespace splam {

struct PointSensor {
  double max_range_m = 5.0;   ///< +inf = no range limit
  double min_range_m = 0.05;  ///< closer features are not measured
  double fov_half_angle_rad = 0.7853981633974483;  ///< >= pi: no limit
  double sigma_range_m = 0.2;
  double sigma_bearing_rad = 0.017453292519943295;

  Eigen::Matrix2d Covariance() const;
  /// Whether a point at world `p` is in the footprint of `pose`.
  bool Sees(const Eigen::Vector3d& pose, const Eigen::Vector2d& p) const;
  bool IsValid(std::string* error) const;
};

/// Everything the point active-SLAM planners are built from.
struct ActiveSlamSetup {
  UnicycleNoise motion_noise;  ///< what the EKF is told (P_w, q)
  PointSensor sensor;
  double dt_s = 0.4;
  double speed_mps = 0.2;
  double max_omega_radps = 0.2617993877991494;  ///< pi / 12
  int num_options = 5;  ///< N_omega turn rates in [-max, max] at speed
  /// The feasible region: |x|, |y| <= world_half_size_m - boundary_margin_m.
  double world_half_size_m = 10.0;
  double boundary_margin_m = 0.3;
  EetsOptions eets;   ///< horizon D, doubling, threads
  uint64_t seed = 1;  ///< for the random planner
  /// The fixed planner's option index (default: the gentlest left turn).
  int fixed_option = -1;

  bool IsValid(std::string* error) const;
  /// The N_omega candidate controls (v = speed, omega evenly spaced).
  std::vector<UnicycleControl> Controls() const;
  /// The stop-and-turn control applied when nothing is feasible.
  UnicycleControl StopAndTurn() const;
  /// The box limit on |x| and |y|: world_half_size_m - boundary_margin_m.
  double BoxLimit() const { return world_half_size_m - boundary_margin_m; }
};

/// The planning state: mean zeta (3 + 2J) and covariance P.
struct SlamPrediction {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
  int observations = 0;  ///< feature observations predicted so far
};

/// One step of eq. 4.16 in place: noise-free motion of the mean with
/// `control`, covariance prediction, then the zero-innovation update with
/// every feature the sensor sees from the predicted pose. Returns the number
/// of features observed.
int PredictStepUnderAssumptions(const ActiveSlamSetup& setup,
                                const UnicycleControl& control,
                                SlamPrediction* state);

/// trace(P) / rows.
double TracePerRow(const Eigen::MatrixXd& covariance);

/// How much of a map's uncertainty is one rigid motion of the whole map
/// about the world origin (the start): the least-squares rigid part
/// g = (G^T G)^-1 G^T e of the feature errors e, G the 2J x 3 Jacobian of
/// the features' positions with respect to a small motion (tx, ty, theta)
/// about the origin, has covariance S = A P_ff A^T, A = (G^T G)^-1 G^T.
/// The fit also takes in the common rotation that far features pick up
/// from the robot's heading drift on its way out to them, which later loops
/// reduce, so it is not what the start alone fixes (ComputeStartRotation).
struct RigidMapUncertainty {
  /// trace(G S G^T) / trace(P_ff): 1 when all the uncertainty is rigid.
  double fraction = 0.0;
  double sigma_x_m = 0.0, sigma_y_m = 0.0, sigma_theta_rad = 0.0;
};
/// Of the state (x, y, theta, f_1x, f_1y, ...) with covariance P; errors:
/// sizes that do not match, fewer than 2 features, non-finite input,
/// features that do not fix a rotation (G^T G singular: all at one point).
Status ComputeRigidMapUncertainty(const Eigen::VectorXd& mean,
                                  const Eigen::MatrixXd& covariance,
                                  RigidMapUncertainty* out);

/// How well the features seen from the known start fix the map's rotation
/// about the start, and what that one rotation alone costs the whole map.
/// theta = the mean bearing from `start` of the features listed in
/// `start_features`, each a feature index j of the state (x, y, theta, f_0,
/// f_1, ...), i.e. state rows 3 + 2j and 4 + 2j; sigma_theta_rad =
/// sqrt(a^T P a), a its gradient (each feature's bearing moves by
/// (-dy, dx) / r^2 per unit of position). A rotation of the whole map by that
/// sigma about the start moves every feature j by sigma * r_j across its line
/// of sight, so
///   trace_per_row = sigma^2 * sum_j |f_j - start|^2 / rows
/// (every feature, start or not; rows = the whole state, as TracePerRow) is
/// the trace per row that rotation alone leaves in the features, even if the
/// map's shape were exact (the shape itself, the translation and the pose
/// add to it). Errors: sizes that do not match, no start features, an index
/// out of range or listed twice, a start feature at the start itself,
/// non-finite input.
///
/// conditional_trace_per_row is the other side of the same question: the
/// trace per row of P conditioned on the start features' positions,
///   trace(P_rr - P_rs P_ss^-1 P_sr) / rows
/// (s = the start features' rows, r = every other row; the start rows are
/// then exact and count 0). It is what would remain if the start features
/// were known exactly, the part of the map's uncertainty that the path
/// after the start shapes; TracePerRow(P) minus it is what the start
/// features' own uncertainty leaves in the map. -1 when P_ss is not
/// positive definite.
struct StartRotation {
  double sigma_theta_rad = 0.0;
  double trace_per_row = 0.0;
  double conditional_trace_per_row = -1.0;
};
Status ComputeStartRotation(const Eigen::VectorXd& mean,
                            const Eigen::MatrixXd& covariance,
                            const Eigen::Vector2d& start,
                            const std::vector<int>& start_features,
                            StartRotation* out);

/// Copies a Belief (agent_states[0] pose, feature_means, joint_covariance)
/// into a SlamPrediction. Error on inconsistent sizes.
Status PredictionFromBelief(const Belief& belief, SlamPrediction* state);

/// Builds a Belief from an EKF-style mean / covariance (feature_information
/// = inverse of each feature's 2x2 block).
Belief BeliefFromSlamState(const Eigen::VectorXd& mean,
                           const Eigen::MatrixXd& covariance);

/// Whether `position` is feasible (inside the box, outside every no-go zone).
bool PositionFeasible(const ActiveSlamSetup& setup,
                      const PlanningConstraints& constraints,
                      const Eigen::Vector2d& position);

/// How far `position` violates the constraints, summed over them: its
/// excess over the box limit in x and in y, plus its depth inside every
/// no-go zone. 0 exactly when PositionFeasible.
double PositionViolation(const ActiveSlamSetup& setup,
                         const PlanningConstraints& constraints,
                         const Eigen::Vector2d& position);

/// The control applied when no branch is feasible from `pose`. If `pose` is
/// itself feasible: stop and turn (4.6.4). If it is not (the estimate drifted
/// past the box, or a feature's no-go zone moved onto it), turning on the spot
/// would never make a branch feasible and the robot would spin for ever, so
/// the control is the one of Controls() and the two turns on the spot (+ and
/// - max turn rate) whose next position has the smallest PositionViolation;
/// ties (the turns on the spot) go to the smaller violation after one more
/// straight step, then to the earliest. The robot drives out as fast as it
/// can, or turns the short way until a step leads out. `escape` (optional)
/// says which case it was.
UnicycleControl FallbackControl(const ActiveSlamSetup& setup,
                                const PlanningConstraints& constraints,
                                const Eigen::Vector3d& pose,
                                bool* escape = nullptr);

/// MPC over the EKF-predicted covariance by EETS ("mpc").
class PointMpcPlanner : public Planner {
 public:
  explicit PointMpcPlanner(ActiveSlamSetup setup) : setup_(std::move(setup)) {}
  std::string name() const override { return "mpc"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override;

 private:
  ActiveSlamSetup setup_;
};

/// The same options, one picked uniformly among the feasible first steps
/// ("random"); stop and turn when none is.
class RandomControlPlanner : public Planner {
 public:
  explicit RandomControlPlanner(ActiveSlamSetup setup);
  std::string name() const override { return "random"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override;

 private:
  ActiveSlamSetup setup_;
  uint64_t state_;
};

/// Always the same control ("fixed", the thesis' constant v and omega), even
/// when infeasible (the thesis: it "guarantees loop closure but not
/// constraint satisfaction").
class FixedControlPlanner : public Planner {
 public:
  explicit FixedControlPlanner(ActiveSlamSetup setup)
      : setup_(std::move(setup)) {}
  std::string name() const override { return "fixed"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override;

 private:
  ActiveSlamSetup setup_;
};

}  // namespace splam
