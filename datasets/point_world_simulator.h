// A seeded point-landmark world: a unicycle robot drives a circuit among
// point landmarks and observes them with a range-bearing sensor. It emits the
// same Graph the readers produce, plus the ground truth, for consistency
// (NEES Monte Carlo) and estimator comparisons (EKF vs smoothing).
//
// Frames and units: world frame centred on the square world, poses
// T_world_robot = (x [m], y [m], theta [rad]); observations (range [m],
// bearing [rad]) in the observing robot's frame (factors/range_bearing_factor).
//
// Time: step k (0 <= k < steps) applies control k over dt and moves the robot
// from time k to time k + 1. Graph pose i is the robot at step pose_steps[i]:
// every observation_every_steps steps, and at the last step.
//
// Noise (what the estimator is told is exactly what the simulator draws):
//  - The TRUE robot follows the commanded controls u_k (UnicycleStep). The
//    estimator receives the MEASURED controls u_k + w_k, w_k ~ N(0, P_w),
//    P_w = diag(sigma_v^2, sigma_omega^2) (thesis eq. 5.20).
//  - IntegrateOdometry adds the stabilising noise Q = q * I * dt per moving
//    step (eq. 5.21) to Lambda. Unless truth_has_stabilising_noise is false,
//    the true pose gets that noise too (N(0, q dt) on x, y, theta after each
//    moving step; isotropic in x, y, so the world frame and pose a's frame give
//    the same distribution). Without it the estimator is told about noise that
//    is not there and the odometry NEES falls below 3 (2.43 with the
//    defaults, over 100000 edges: Q is a large part of the small lateral
//    variance).
//  - Odometry edge a -> b: T_ab = IntegrateOdometry(measured controls) with
//    covariance Lambda (eq. 5.40), Lambda being the covariance of the additive
//    error (true - measured) in pose a's frame. The relative-pose factor's
//    error is e = Between(T_ab, Between(T_w_a, T_w_b)), whose translation is
//    in the MEASURED frame b: e = J (true - measured) with
//    J = diag(R(theta_ab)^T, 1), so the edge stores the information of e,
//    J Lambda^-1 J^T (J is orthogonal). Then e ~ N(0, information^-1) to
//    first order.
//  - Range-bearing edge: z = h(true pose, true landmark) + N(0, diag(sigma_r^2,
//    sigma_b^2)), bearing wrapped to (-pi, pi], information = the inverse.
//    A landmark is observed when its TRUE range is in [min_range, max_range]
//    and its TRUE bearing within +-field_of_view_half_angle. Association is
//    known (the edge names the landmark id).
//
// Control policy: constant speed; the turn rate steers towards a closed
// circuit of waypoints (num_waypoints on a circle of circuit_radius around the
// centre, each jittered by up to waypoint_jitter in x and y), visited in
// order, forever. The robot laps the circuit, so it revisits places and
// re-observes landmarks (loops). omega = clamp(heading_gain * wrap(bearing to
// waypoint - theta), +-max_omega), computed from the true pose.
//
// Determinism: everything is drawn from std::mt19937 (whose output sequence
// the standard fixes) seeded with std::seed_seq{seed, stream}, one stream each
// for landmarks, waypoints, control noise, sensor noise and truth noise, and
// converted to uniform / Gaussian numbers by this file's own code (not the
// implementation-defined std:: distributions). The same seed gives the same
// run bit for bit (on one platform's libm), and changing e.g. the number of
// landmarks does not change the control noise.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "factors/angle.h"
#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"

namespace splam {

/// Landmark j of a simulated world has id kPointWorldLandmarkIdBase + j
/// (disjoint from the pose ids 0..N-1).
constexpr LandmarkId kPointWorldLandmarkIdBase = 1000000;

struct PointWorldOptions {
  // World: the square [-world_size_m / 2, world_size_m / 2]^2.
  double world_size_m = 20.0;
  int num_landmarks = 30;  ///< uniform in the world square.
  Eigen::Vector3d start_pose = Eigen::Vector3d::Zero();  ///< T_world_robot.

  // Time.
  int steps = 1000;  ///< number of controls T; the run spans steps * dt_s.
  double dt_s = 0.1;

  // Control policy (commanded controls).
  double speed_mps = 0.5;
  double circuit_radius_m = 5.0;
  int num_waypoints = 8;
  double waypoint_jitter_m = 1.0;   ///< uniform in [-j, j] on x and on y.
  double waypoint_reached_m = 1.0;  ///< switch to the next waypoint inside.
  double heading_gain_per_s = 1.5;  ///< omega = gain * heading error.
  double max_omega_radps = 0.6;

  // Odometry noise (factors/motion_model.h UnicycleNoise).
  double sigma_v_mps = 0.05;
  double sigma_omega_radps = 2.0 * kPi / 180.0;
  double stabilising_noise_per_s = 1e-6;  ///< q in Q = q * I * dt.
  /// Perturb the true motion with Q too (see the file comment).
  bool truth_has_stabilising_noise = true;

  // Range-bearing sensor.
  int observation_every_steps = 5;  ///< K: a graph pose every K steps.
  double max_range_m = 6.0;
  double min_range_m = 0.1;
  double field_of_view_half_angle_rad = kPi / 2.0;
  double sigma_range_m = 0.05;
  double sigma_bearing_rad = kPi / 180.0;

  /// The noise model IntegrateOdometry is given (and an EKF should use).
  UnicycleNoise OdometryNoise() const;

  bool IsValid(std::string* error) const;
};

struct PointWorldRun {
  Graph graph;
  /// True T_world_robot of every graph pose, in graph.poses order.
  std::vector<Eigen::Vector3d> true_poses;
  /// Step index (0..steps) of every graph pose, in graph.poses order.
  std::vector<int> pose_steps;
  /// Every landmark of the world (observed or not), by id.
  std::map<LandmarkId, Eigen::Vector2d> true_landmarks;
  /// What the robot was told to do, one per step.
  std::vector<UnicycleControl> commanded_controls;
  /// What odometry reported (commanded + noise), one per step; the odometry
  /// edges integrate these.
  std::vector<UnicycleControl> measured_controls;
  /// The circuit the controller steered along.
  std::vector<Eigen::Vector2d> waypoints;
};

/// Simulates one run. Graph: poses 0..N-1 (pose 0 has_initial at the true
/// start pose, the others has_initial = false); landmarks observed at least
/// once, in order of first observation, has_initial = false; edges in time
/// order: the observations of pose 0, then for each later pose its odometry
/// edge from the previous pose followed by its observations (by landmark id).
/// Errors: invalid options, a null `run`, a non-positive-definite Lambda.
/// On error *run is left untouched.
Status SimulatePointWorld(const PointWorldOptions& options, uint32_t seed,
                          PointWorldRun* run);

}  // namespace splam
