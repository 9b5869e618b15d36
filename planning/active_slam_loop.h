// The closed active-SLAM loop of thesis chapter 4: simulate -> estimate (the
// EKF or the smoother, planning/active_estimator.h) -> plan (a planner from
// ActiveSlamPlanners() on the estimator's belief) -> act, and the thesis'
// set-ups as presets.
//
// World: point landmarks drawn by datasets/point_world_simulator.h (its
// landmark stream, so a seed gives the same layout as SimulatePointWorld);
// the closed loop then moves the TRUE robot with the commanded control
// (UnicycleStep) plus the stabilising noise N(0, q dt) while moving, gives the
// EKF the measured control (commanded + N(0, P_w)), and observes every
// landmark in the true sensor footprint with range-bearing noise Sigma
// (known association). The estimator is told exactly these noises.
//
// Per step: constraints = 0.3 m no-go discs around every ESTIMATED feature;
// plan; if no control is feasible the robot stops and turns on the spot
// (counted in infeasible_stops), or, when its estimated position already
// violates a constraint, heads out of it (FallbackControl; counted in
// infeasible_stops and escape_moves, stop_reason "escape"). Coverage = share of
// the exploration grid (planning/mode_machine.h, spacing 0.5 x range) explored
// from the TRUE pose (within sensor range,
// AttractorOptions::explored_needs_fov).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "factors/graph.h"
#include "factors/status.h"
#include "planning/active_estimator.h"
#include "planning/attractor.h"

namespace splam {

struct ActivePreset {
  std::string name;
  ActivePlannerSetup planner_setup;
  int num_landmarks = 22;
  int steps = 3000;
  /// Exactly this many landmarks visible from the start pose (-1: any).
  int visible_at_start = 3;
  /// Noise levels (sigma_v [m/s], sigma_omega [rad/s]) of the preset's
  /// table; planner_setup uses noise_levels[0].
  std::vector<Eigen::Vector2d> noise_levels;
};

/// "ch4-noise" (4.4.3.2, Table 4-1) or "ch4-attractor" (4.5.4, Table 4-2).
Status GetActivePreset(const std::string& name, ActivePreset* preset);

struct ActiveWorld {
  std::map<LandmarkId, Eigen::Vector2d> landmarks;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
};

/// The preset's landmarks for `seed` (resampled with derived seeds until
/// exactly visible_at_start are seen from the start and none is within 1 m
/// of it). Deterministic.
Status MakeActiveWorld(const ActivePreset& preset, uint32_t seed,
                       ActiveWorld* world);

struct ActiveStepRecord {
  int step = 0;
  Eigen::Vector3d true_pose = Eigen::Vector3d::Zero();
  Eigen::Vector3d estimated_pose = Eigen::Vector3d::Zero();
  double trace_per_row = 0.0;
  /// The estimate's pose covariance and the pose NEES (x, y, theta; the
  /// heading error wrapped), -1 while the covariance is not positive
  /// definite (the known start pose).
  Eigen::Matrix3d pose_covariance = Eigen::Matrix3d::Zero();
  double pose_nees = -1.0;
  double coverage_pct = 0.0;
  int features = 0;
  std::string mode = "none";
  bool has_attractor = false;
  Eigen::Vector2d attractor = Eigen::Vector2d::Zero();
  /// The mode machine's reference point (exploration point or feature)
  /// the attractor leads to; valid when has_attractor.
  Eigen::Vector2d reference = Eigen::Vector2d::Zero();
  double plan_ms = 0.0;
  /// StopReasonName of the plan, or "escape" for a plan counted in
  /// ActiveRunResult::escape_moves.
  std::string stop_reason;
};

struct ActiveRunResult {
  std::vector<ActiveStepRecord> records;
  double coverage_pct = 0.0;
  int steps_to_full_coverage = -1;
  double final_trace_per_row = 0.0;
  double ms_per_plan = 0.0;
  /// Plans with no feasible branch, and those of them made from an estimate
  /// that already violated a constraint, whose control is FallbackControl's
  /// way out (a drive, or a turn on the spot towards one).
  int infeasible_stops = 0;
  int escape_moves = 0;
  int features_found = 0;
  /// Mean pose NEES over the steps that have one (3 for a consistent
  /// estimator), and its count.
  double mean_pose_nees = 0.0;
  int nees_steps = 0;
  std::vector<ModeTransition> transitions;
  /// The features seen from the known start, and the rotation of the map
  /// about the start that they fix (ComputeStartRotation) right after that
  /// first observation and at the end, with the trace per row that rotation
  /// alone leaves in the final map. -1 when it is not defined: nothing seen
  /// from the start, or a start feature estimated at the start itself.
  int start_features = 0;
  double start_rotation_sigma0_rad = -1.0;
  double start_rotation_sigma_rad = -1.0;
  double start_rotation_trace_per_row = -1.0;
  /// The final trace per row if the start features were known exactly
  /// (StartRotation::conditional_trace_per_row); -1 when not defined.
  double start_conditional_trace_per_row = -1.0;
  /// NEES of the whole final belief (pose and every feature) against the
  /// truth (StateNees), chi2 with final_nees_dof = mean.size() degrees of
  /// freedom when the estimator is consistent; -1 (and dof 0) when the
  /// covariance is not positive definite. (Bad input to StateNees is an
  /// error of RunActiveSlam.)
  double final_nees = -1.0;
  int final_nees_dof = 0;
  /// e^T e / rows of the final belief against the truth (StateError):
  /// the squared error that final_trace_per_row predicts (their expected
  /// values are equal when the estimator is consistent), so planners can
  /// be compared on their maps' true error, not only on their covariance.
  double final_sq_error_per_row = -1.0;
  // Final estimate (for pictures): mean, covariance, feature ids.
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
  std::vector<LandmarkId> feature_ids;
  std::vector<Eigen::Vector2d> exploration_points;  ///< the full grid
};

struct ActiveRunOptions {
  ActivePlannerSetup setup;
  std::string planner = "mpc";
  int steps = 1000;
  uint32_t seed = 1;  ///< noise streams
  /// The estimator; its motion_noise is set from setup.slam.motion_noise.
  ActiveEstimatorOptions estimator;
};

/// The error e = estimate - truth of a belief [x, y, theta, f_1, ..., f_J]
/// with feature ids `ids`: the heading error wrapped, features matched by
/// id. Errors name what is wrong, and leave *error as it was: no output,
/// a size that does not match the ids, an id the world does not have, a
/// non-finite mean, true pose or true feature.
Status StateError(const Eigen::VectorXd& mean,
                  const std::vector<LandmarkId>& ids,
                  const Eigen::Vector3d& true_pose,
                  const std::map<LandmarkId, Eigen::Vector2d>& landmarks,
                  Eigen::VectorXd* error);

/// NEES e^T P^-1 e of a belief [x, y, theta, f_1, ..., f_J] with feature
/// ids `ids` against the true pose and landmarks: the heading error is
/// wrapped, features are matched by id; -1 when P is not positive definite
/// (as for the pose NEES). Errors name what is wrong, and leave *nees as it
/// was: no output, sizes that do not match, an id the world does not have, a
/// non-finite mean, covariance, true pose or true feature.
Status StateNees(const Eigen::VectorXd& mean, const Eigen::MatrixXd& covariance,
                 const std::vector<LandmarkId>& ids,
                 const Eigen::Vector3d& true_pose,
                 const std::map<LandmarkId, Eigen::Vector2d>& landmarks,
                 double* nees);

/// Runs the loop. `after_step` (optional) sees the belief's state dimension and
/// the record after every step. Errors: unknown planner or estimator, invalid
/// setup, an estimator or planner error (named with its step).
Status RunActiveSlam(
    const ActiveWorld& world, const ActiveRunOptions& options,
    ActiveRunResult* result,
    const std::function<void(int state_dim, const ActiveStepRecord&)>&
        after_step = {});

}  // namespace splam
