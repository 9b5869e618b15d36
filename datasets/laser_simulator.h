// Laser simulation in a polygon World (thesis 5.7): ray casting against the
// walls, and a unicycle robot driving the world's waypoint route with
// control noise (eq. 5.19-5.20), scanning every `scan_every_steps` steps.
//
// Noise (what the estimator is told is what the simulator draws, as in
// datasets/point_world_simulator.h):
//  - ranges: true range + N(0, sigma_range^2); no bearing noise. A beam whose
//    true range exceeds max_range_m, or that hits nothing, reads max_range_m
//    (no return). Noisy ranges are clamped to [0, max_range_m].
//  - the TRUE robot follows the commanded controls (plus the stabilising
//    noise Q = q I dt per moving step, eq. 5.21); odometry reports the
//    MEASURED controls u + N(0, P_w). The relative pose between consecutive
//    scans is IntegrateOdometry(measured controls) with covariance Lambda.
//
// Controller: steer at the next waypoint with omega = clamp(gain * heading
// error, +-max_omega), v = max_speed * max(0, cos(error))^2 (turns in place
// when facing away). The thesis' robot was limited to pi/36 rad/s because
// its planner chose slow arcs; a waypoint route through doorways needs
// tighter turns, so max_omega defaults to 0.3 rad/s (configurable).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "datasets/world.h"
#include "factors/laser_scan.h"
#include "factors/motion_model.h"
#include "factors/status.h"

namespace splam {

struct LaserOptions {
  int num_beams = 361;
  double min_bearing_rad = -kPi / 2.0;
  double max_bearing_rad = kPi / 2.0;
  double max_range_m = 8.0;
  double sigma_range_m = 0.02;

  bool IsValid(std::string* error) const;
};

/// True range along one ray from `origin` at world angle `angle_rad`, and the
/// index of the wall hit (-1 and +infinity when nothing is hit).
double CastRay(const World& world, const Eigen::Vector2d& origin,
               double angle_rad, int* wall_index);

/// A scan from the sensor at T_w_sensor. `hit_wall` (optional) receives the
/// wall index per beam (-1 for no return). Noise from `seed`/`stream` through
/// the caller-provided Gaussian draws: pass `gaussian` = nullptr for a
/// noise-free scan.
template <typename GaussianFn>
LaserScan SimulateScan(const World& world, const Eigen::Vector3d& T_w_sensor,
                       const LaserOptions& options, GaussianFn* gaussian,
                       std::vector<int>* hit_wall);

struct LaserWorldOptions {
  int steps = 3000;
  double dt_s = 0.055;
  int scan_every_steps = 50;
  double max_speed_mps = 0.5;
  double max_omega_radps = 0.3;
  double heading_gain_per_s = 1.5;
  double waypoint_reached_m = 0.3;
  double sigma_v_mps = 0.05;
  double sigma_omega_radps = 2.0 * kPi / 180.0;
  double stabilising_noise_per_s = 1e-6;
  LaserOptions laser;

  UnicycleNoise OdometryNoise() const;
  bool IsValid(std::string* error) const;
};

struct LaserWorldRun {
  /// One entry per scan (scan 0 at step 0, then every scan_every_steps).
  std::vector<LaserScan> scans;
  std::vector<Eigen::Vector3d> true_poses;
  std::vector<std::vector<int>> hit_wall;  ///< per scan, per beam.
  /// odometry[i] = relative pose from scan i to scan i + 1, with Lambda.
  std::vector<RelativePoseWithCovariance> odometry;
  /// The true pose at every step (for pictures).
  std::vector<Eigen::Vector3d> true_path;
};

/// Simulates one run in `world` (which must have waypoints). Errors: invalid
/// options, a world without waypoints, a null run.
Status SimulateLaserWorld(const World& world, const LaserWorldOptions& options,
                          uint32_t seed, LaserWorldRun* run);

}  // namespace splam

#include "datasets/laser_simulator_impl.h"
