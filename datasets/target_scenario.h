// Simulated multi-robot bearing-only target localisation worlds (thesis
// 3.8.1): robots with a bearing sensor, stationary targets with a prior
// "from satellite surveillance" that is far from certain.
//
// Frames: world, metres, radians counter-clockwise from +x. A bearing is
// measured in the robot frame (factors/bearing_factor.h ObserveBearing).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "factors/angle.h"
#include "factors/status.h"

namespace splam {

struct TargetScenario2d {
  // Robots and their bearing sensor (3.8.1).
  std::vector<Eigen::Vector3d> robot_start;  ///< (x, y, theta) [m, rad]
  double speed_mps = 2.0;
  double max_turn_rate_radps = kPi / 6.0;
  double dt_s = 1.0;
  int substeps = 10;
  double fov_half_angle_rad = kPi / 2.0;
  double max_range_m = 20.0;
  double bearing_sigma_rad = 0.03;
  double nogo_radius_m = 2.0;
  // Targets: truth and the prior the filter starts from.
  std::vector<Eigen::Vector2d> targets;
  std::vector<Eigen::Vector2d> prior_means;
  std::vector<Eigen::Matrix2d> prior_covariances;
};

struct TargetScenario2dOptions {
  int robots = 2;
  int targets = 2;
  double area_m = 30.0;  ///< square [0, area]^2 (900 m^2 in the thesis)
  /// Prior 1-sigma axes [m]; orientation random per target.
  double prior_sigma_major_m = 4.0;
  double prior_sigma_minor_m = 1.5;
  /// Robots after the first start 1.5 m to its left with its heading (the
  /// thesis' extreme case for uncoordinated planning, 3.9.1.3).
  bool clustered_start = false;
};

/// A random world of the 3.8.1 kind: targets in the central half of the area
/// (>= 6 m apart), robots near the border heading roughly inwards (>= 8 m
/// from every target), prior means drawn from the prior around the truth.
/// Deterministic in `seed`. An error if the counts or sizes are out of range,
/// or if 10000 draws in a row find no place for the next target or start
/// (15 m x 15 m holds about 6 targets 6 m apart at random).
Status MakeTargetScenario2d(const TargetScenario2dOptions& options,
                            uint64_t seed, TargetScenario2d* scenario);

/// The UAV world of thesis 3.8.2: UAVs at constant altitude and speed with a
/// downward camera (factors/uav_camera.h), targets on the ground estimated in
/// 3D, no-go zone around each target estimate = the major semi-axis of its
/// horizontal 95 % ellipse + a safety distance (it shrinks as the target
/// becomes certain).
struct TargetScenarioUav {
  std::vector<Eigen::Vector3d> robot_start;  ///< (x, y, yaw) [m, rad]
  std::vector<double> altitudes_m;           ///< per UAV (200, 250, ...)
  double speed_mps = 30.0;
  double max_bank_rad = kPi / 6.0;
  double pitch_rad = 0.0;
  double dt_s = 1.0;
  int substeps = 10;
  double fov_half_angle_rad = kPi / 12.0;
  double bearing_sigma_rad = kPi / 36.0;  ///< azimuth and elevation
  double safety_distance_m = 30.0;
  std::vector<Eigen::Vector3d> targets;  ///< z = 0 (the ground)
  std::vector<Eigen::Vector3d> prior_means;
  std::vector<Eigen::Matrix3d> prior_covariances;

  /// No-go radius around an estimate with covariance `covariance` (3x3):
  /// sqrt(chi2_2(0.95) lambda_max(horizontal block)) + safety distance.
  double NoGoRadius(const Eigen::Matrix3d& covariance) const;
};

struct TargetScenarioUavOptions {
  int robots = 2;
  int targets = 3;
  double area_m = 600.0;  ///< targets in the central half of [0, area]^2
  double min_target_separation_m = 100.0;
  double min_start_distance_m = 200.0;  ///< UAV start to every target
  /// Prior 1-sigma [m]: horizontal axes (random orientation), vertical.
  double prior_sigma_major_m = 30.0;
  double prior_sigma_minor_m = 15.0;
  double prior_sigma_vertical_m = 15.0;
  double first_altitude_m = 200.0;  ///< UAV k flies 50 k m higher
};

/// A random 3.8.2 world: targets on the ground in the central half of the
/// area, UAVs within 100 m of its border heading roughly inwards (at least
/// min_start_distance_m from every target), prior means drawn from the
/// prior. Deterministic in `seed`. Errors as MakeTargetScenario2d.
Status MakeTargetScenarioUav(const TargetScenarioUavOptions& options,
                             uint64_t seed, TargetScenarioUav* scenario);

/// A camera measurement (azimuth, elevation) of `target` from the UAV state
/// (x, y, z, roll, pitch, yaw) with N(0, sigma^2) noise on both, or false if
/// the target is outside the footprint (eq. 3.35-3.36).
bool SimulateUavCamera(const Eigen::Matrix<double, 6, 1>& uav,
                       const Eigen::Vector3d& target, double fov_half_angle_rad,
                       double sigma_rad, std::mt19937_64* rng,
                       Eigen::Vector2d* z);

/// A bearing from `pose` to `target` with N(0, sigma^2) noise, or false if
/// the target is out of range or outside the field of view.
bool SimulateBearing(const Eigen::Vector3d& pose, const Eigen::Vector2d& target,
                     double fov_half_angle_rad, double max_range_m,
                     double sigma_rad, std::mt19937_64* rng, double* bearing);

}  // namespace splam
