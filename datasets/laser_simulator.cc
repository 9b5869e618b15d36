#include "datasets/laser_simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "datasets/internal/rng.h"
#include "factors/se2.h"

namespace splam {
namespace {

enum Stream : uint32_t {
  kControlStream = 11,
  kRangeStream = 12,
  kTruthStream = 13
};

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

bool LaserOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (num_beams < 2) {
    os << "num_beams must be >= 2, got " << num_beams;
  } else if (!(Finite(min_bearing_rad) && Finite(max_bearing_rad) &&
               min_bearing_rad < max_bearing_rad &&
               max_bearing_rad - min_bearing_rad <= kTwoPi)) {
    os << "need min_bearing_rad < max_bearing_rad within 2 pi";
  } else if (!(Finite(max_range_m) && max_range_m > 0)) {
    os << "max_range_m must be positive, got " << max_range_m;
  } else if (!(Finite(sigma_range_m) && sigma_range_m > 0)) {
    os << "sigma_range_m must be positive, got " << sigma_range_m;
  } else {
    return true;
  }
  if (error != nullptr) *error = "LaserOptions: " + os.str();
  return false;
}

double CastRay(const World& world, const Eigen::Vector2d& origin,
               double angle_rad, int* wall_index) {
  const Eigen::Vector2d u(std::cos(angle_rad), std::sin(angle_rad));
  double best = std::numeric_limits<double>::infinity();
  int best_wall = -1;
  for (size_t i = 0; i < world.walls.size(); ++i) {
    const Eigen::Vector2d a = world.walls[i].a;
    const Eigen::Vector2d e = world.walls[i].b - a;
    // origin + t u = a + s e  ->  [u, -e] [t; s] = a - origin.
    const double det = -u(0) * e(1) + u(1) * e(0);
    if (std::abs(det) < 1e-12) continue;  // parallel
    const Eigen::Vector2d w = a - origin;
    const double t = (-w(0) * e(1) + w(1) * e(0)) / det;
    const double s = (u(0) * w(1) - u(1) * w(0)) / det;
    if (t > 1e-9 && s >= 0.0 && s <= 1.0 && t < best) {
      best = t;
      best_wall = static_cast<int>(i);
    }
  }
  if (wall_index != nullptr) *wall_index = best_wall;
  return best;
}

UnicycleNoise LaserWorldOptions::OdometryNoise() const {
  UnicycleNoise noise;
  noise.sigma_v_mps = sigma_v_mps;
  noise.sigma_omega_radps = sigma_omega_radps;
  noise.stabilising_noise_per_s = stabilising_noise_per_s;
  return noise;
}

bool LaserWorldOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (steps < 1) {
    os << "steps must be >= 1, got " << steps;
  } else if (!(Finite(dt_s) && dt_s > 0)) {
    os << "dt_s must be positive, got " << dt_s;
  } else if (scan_every_steps < 1) {
    os << "scan_every_steps must be >= 1, got " << scan_every_steps;
  } else if (!(Finite(max_speed_mps) && max_speed_mps >= 0 &&
               Finite(max_omega_radps) && max_omega_radps > 0 &&
               Finite(heading_gain_per_s) && heading_gain_per_s > 0 &&
               Finite(waypoint_reached_m) && waypoint_reached_m > 0)) {
    os << "speeds, gain and waypoint_reached_m must be finite and positive";
  } else if (!(Finite(sigma_v_mps) && sigma_v_mps >= 0 &&
               Finite(sigma_omega_radps) && sigma_omega_radps >= 0)) {
    os << "sigma_v_mps and sigma_omega_radps must be >= 0";
  } else if (!(Finite(stabilising_noise_per_s) &&
               stabilising_noise_per_s > 0)) {
    os << "stabilising_noise_per_s must be positive (keeps Lambda SPD)";
  } else if (!laser.IsValid(error)) {
    return false;
  } else {
    return true;
  }
  if (error != nullptr) *error = "LaserWorldOptions: " + os.str();
  return false;
}

Status SimulateLaserWorld(const World& world, const LaserWorldOptions& options,
                          uint32_t seed, LaserWorldRun* run) {
  if (run == nullptr) return Status::Error("SimulateLaserWorld: null run");
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  if (world.waypoints.empty()) {
    return Status::Error("SimulateLaserWorld: world '" + world.name +
                         "' has no waypoints to drive");
  }
  internal::Rng control_rng(seed, kControlStream);
  internal::Rng range_rng(seed, kRangeStream);
  internal::Rng truth_rng(seed, kTruthStream);
  auto range_noise = [&range_rng]() { return range_rng.Gaussian(); };
  const UnicycleNoise noise = options.OdometryNoise();
  const double truth_sigma =
      std::sqrt(options.stabilising_noise_per_s * options.dt_s);

  LaserWorldRun out;
  Eigen::Vector3d T_w_true = world.start;
  auto scan_now = [&]() {
    std::vector<int> hits;
    out.scans.push_back(
        SimulateScan(world, T_w_true, options.laser, &range_noise, &hits));
    out.hit_wall.push_back(std::move(hits));
    out.true_poses.push_back(T_w_true);
  };
  scan_now();
  out.true_path.push_back(T_w_true);
  size_t waypoint = 0;
  std::vector<UnicycleControl> segment;
  for (int k = 0; k < options.steps; ++k) {
    Eigen::Vector2d to_target = world.waypoints[waypoint] - T_w_true.head<2>();
    if (to_target.norm() < options.waypoint_reached_m) {
      waypoint = (waypoint + 1) % world.waypoints.size();
      to_target = world.waypoints[waypoint] - T_w_true.head<2>();
    }
    const double heading_error =
        WrapAngle(std::atan2(to_target(1), to_target(0)) - T_w_true(2));
    UnicycleControl commanded;
    const double c = std::max(0.0, std::cos(heading_error));
    commanded.v_mps = options.max_speed_mps * c * c;
    commanded.omega_radps =
        std::clamp(options.heading_gain_per_s * heading_error,
                   -options.max_omega_radps, options.max_omega_radps);
    commanded.dt_s = options.dt_s;
    UnicycleControl measured = commanded;
    measured.v_mps += options.sigma_v_mps * control_rng.Gaussian();
    measured.omega_radps += options.sigma_omega_radps * control_rng.Gaussian();
    T_w_true = UnicycleStep<double>(T_w_true, commanded.v_mps,
                                    commanded.omega_radps, options.dt_s);
    if (measured.IsMoving()) {
      for (int i = 0; i < 3; ++i)
        T_w_true(i) += truth_sigma * truth_rng.Gaussian();
    }
    T_w_true(2) = WrapAngle(T_w_true(2));
    out.true_path.push_back(T_w_true);
    segment.push_back(measured);
    if ((k + 1) % options.scan_every_steps == 0) {
      out.odometry.push_back(IntegrateOdometry(segment, noise));
      segment.clear();
      scan_now();
    }
  }
  *run = std::move(out);
  return Status::Ok();
}

}  // namespace splam
