#include "datasets/target_scenario.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "factors/bearing_factor.h"
#include "factors/chi_square.h"
#include "factors/se2.h"
#include "factors/uav_camera.h"

namespace splam {

namespace {

using Uniform = std::uniform_real_distribution<double>;
using Normal = std::normal_distribution<double>;

// Rejection sampling gives up after this many draws in a row without a place.
constexpr int kMaxRejectedDraws = 10000;

std::string Metres(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g m", x);
  return buffer;
}

// `count` targets uniform in the central half of [0, a]^2, pairwise at least
// `min_separation` apart.
Status DrawTargets(int count, double a, double min_separation, Uniform& unit,
                   std::mt19937_64& rng, std::vector<Eigen::Vector2d>* out) {
  std::vector<Eigen::Vector2d>& targets = *out;
  targets.clear();
  int rejected = 0;
  while (static_cast<int>(targets.size()) < count) {
    const Eigen::Vector2d t(a * (0.25 + 0.5 * unit(rng)),
                            a * (0.25 + 0.5 * unit(rng)));
    bool ok = true;
    for (const Eigen::Vector2d& o : targets) {
      ok &= (o - t).norm() >= min_separation;
    }
    if (ok) {
      targets.push_back(t);
      rejected = 0;
    } else if (++rejected == kMaxRejectedDraws) {
      return Status::Error(
          "no room for " + std::to_string(count) + " targets " +
          Metres(min_separation) + " apart in the central " + Metres(a / 2) +
          " square: " + std::to_string(targets.size()) + " placed, then " +
          std::to_string(kMaxRejectedDraws) + " draws in a row failed");
    }
  }
  return Status::Ok();
}

// A horizontal prior: axes (major, minor) at a random orientation, the mean
// drawn from it around the truth.
void DrawHorizontalPrior(const Eigen::Vector2d& truth, double major,
                         double minor, Uniform& unit, Normal& n01,
                         std::mt19937_64& rng, Eigen::Vector2d* mean,
                         Eigen::Matrix2d* covariance) {
  const Eigen::Matrix2d R = Rotation2(kPi * unit(rng));
  const Eigen::Vector2d sd(major, minor);
  *covariance = R * sd.cwiseProduct(sd).asDiagonal() * R.transpose();
  *mean = truth + R * sd.cwiseProduct(Eigen::Vector2d(n01(rng), n01(rng)));
}

// `count` start poses on a border strip [0, depth] wide of [0, a]^2, at least
// `min_distance` from every target, heading roughly at the centre. With
// `clustered`, every pose after the first is `spacing` * k to its left.
Status DrawBorderStarts(int count, double a, double depth_max,
                        double min_distance,
                        const std::vector<Eigen::Vector2d>& targets,
                        bool clustered, double spacing, Uniform& unit,
                        std::mt19937_64& rng,
                        std::vector<Eigen::Vector3d>* out) {
  std::vector<Eigen::Vector3d>& starts = *out;
  starts.clear();
  int rejected = 0;
  const Eigen::Vector2d centre(a / 2, a / 2);
  while (static_cast<int>(starts.size()) < count) {
    if (clustered && !starts.empty()) {
      const Eigen::Vector3d& first = starts.front();
      const double k = static_cast<double>(starts.size());
      starts.emplace_back(first.x() - spacing * k * std::sin(first.z()),
                          first.y() + spacing * k * std::cos(first.z()),
                          first.z());
      continue;
    }
    const double along = a * unit(rng), depth = depth_max * unit(rng);
    Eigen::Vector2d p;
    switch (static_cast<int>(4 * unit(rng))) {
      case 0:
        p = {along, depth};
        break;
      case 1:
        p = {along, a - depth};
        break;
      case 2:
        p = {depth, along};
        break;
      default:
        p = {a - depth, along};
        break;
    }
    bool ok = true;
    for (const Eigen::Vector2d& t : targets) {
      ok &= (p - t).norm() >= min_distance;
    }
    if (!ok) {
      if (++rejected == kMaxRejectedDraws) {
        return Status::Error(
            "no start " + Metres(min_distance) + " from every target within " +
            Metres(depth_max) +
            " of the area's border: " + std::to_string(starts.size()) + " of " +
            std::to_string(count) + " placed, then " +
            std::to_string(kMaxRejectedDraws) + " draws in a row failed");
      }
      continue;
    }
    rejected = 0;
    const Eigen::Vector2d in = centre - p;
    const double heading =
        WrapAngle(std::atan2(in.y(), in.x()) + 0.8 * (unit(rng) - 0.5));
    starts.emplace_back(p.x(), p.y(), heading);
  }
  return Status::Ok();
}

// The counts and sizes both worlds need.
Status CheckWorldSize(int robots, int targets, double area_m) {
  if (robots < 1 || targets < 1) {
    return Status::Error("target world: robots and targets must be >= 1 (got " +
                         std::to_string(robots) + " and " +
                         std::to_string(targets) + ")");
  }
  if (!(area_m > 0.0) || !std::isfinite(area_m)) {
    return Status::Error("target world: the area must be finite and > 0");
  }
  return Status::Ok();
}

}  // namespace

Status MakeTargetScenario2d(const TargetScenario2dOptions& options,
                            uint64_t seed, TargetScenario2d* scenario) {
  Status status =
      CheckWorldSize(options.robots, options.targets, options.area_m);
  if (!status.ok()) return status;
  std::mt19937_64 rng(seed);
  Uniform unit(0.0, 1.0);
  Normal n01(0.0, 1.0);
  TargetScenario2d s;
  status =
      DrawTargets(options.targets, options.area_m, 6.0, unit, rng, &s.targets);
  if (!status.ok()) return Status::Error("2d world: " + status.message());
  for (const Eigen::Vector2d& t : s.targets) {
    Eigen::Vector2d mean;
    Eigen::Matrix2d cov;
    DrawHorizontalPrior(t, options.prior_sigma_major_m,
                        options.prior_sigma_minor_m, unit, n01, rng, &mean,
                        &cov);
    s.prior_means.push_back(mean);
    s.prior_covariances.push_back(cov);
  }
  status =
      DrawBorderStarts(options.robots, options.area_m, 3.0, 8.0, s.targets,
                       options.clustered_start, 1.5, unit, rng, &s.robot_start);
  if (!status.ok()) return Status::Error("2d world: " + status.message());
  *scenario = std::move(s);
  return Status::Ok();
}

double TargetScenarioUav::NoGoRadius(const Eigen::Matrix3d& covariance) const {
  const Eigen::Matrix2d h = covariance.topLeftCorner<2, 2>();
  const double half_diff = 0.5 * (h(0, 0) - h(1, 1));
  const double max_eig = 0.5 * (h(0, 0) + h(1, 1)) +
                         std::sqrt(half_diff * half_diff + h(0, 1) * h(0, 1));
  return std::sqrt(ChiSquareQuantile(0.95, 2.0) * std::max(0.0, max_eig)) +
         safety_distance_m;
}

Status MakeTargetScenarioUav(const TargetScenarioUavOptions& options,
                             uint64_t seed, TargetScenarioUav* scenario) {
  Status status =
      CheckWorldSize(options.robots, options.targets, options.area_m);
  if (!status.ok()) return status;
  std::mt19937_64 rng(seed);
  Uniform unit(0.0, 1.0);
  Normal n01(0.0, 1.0);
  TargetScenarioUav s;
  std::vector<Eigen::Vector2d> ground;
  status = DrawTargets(options.targets, options.area_m,
                       options.min_target_separation_m, unit, rng, &ground);
  if (!status.ok()) return Status::Error("uav world: " + status.message());
  const double sv = options.prior_sigma_vertical_m;
  for (const Eigen::Vector2d& t : ground) {
    Eigen::Vector2d mean;
    Eigen::Matrix2d cov;
    DrawHorizontalPrior(t, options.prior_sigma_major_m,
                        options.prior_sigma_minor_m, unit, n01, rng, &mean,
                        &cov);
    s.targets.emplace_back(t.x(), t.y(), 0.0);
    s.prior_means.emplace_back(mean.x(), mean.y(), sv * n01(rng));
    Eigen::Matrix3d cov3 = Eigen::Matrix3d::Zero();
    cov3.topLeftCorner<2, 2>() = cov;
    cov3(2, 2) = sv * sv;
    s.prior_covariances.push_back(cov3);
  }
  status = DrawBorderStarts(options.robots, options.area_m, 100.0,
                            options.min_start_distance_m, ground, false, 0.0,
                            unit, rng, &s.robot_start);
  if (!status.ok()) return Status::Error("uav world: " + status.message());
  for (int k = 0; k < options.robots; ++k) {
    s.altitudes_m.push_back(options.first_altitude_m + 50.0 * k);
  }
  *scenario = std::move(s);
  return Status::Ok();
}

bool SimulateUavCamera(const Eigen::Matrix<double, 6, 1>& uav,
                       const Eigen::Vector3d& target, double fov_half_angle_rad,
                       double sigma_rad, std::mt19937_64* rng,
                       Eigen::Vector2d* z) {
  if (!UavCameraSees(uav, target, fov_half_angle_rad)) return false;
  if ((target.head<2>() - uav.head<2>()).norm() < 1e-6) return false;
  std::normal_distribution<double> noise(0.0, sigma_rad);
  const Eigen::Vector2d h = ObserveUavCamera<double>(uav, target);
  const double n0 = noise(*rng);
  const double n1 = noise(*rng);
  *z << WrapAngle(h(0) + n0), h(1) + n1;
  return true;
}

bool SimulateBearing(const Eigen::Vector3d& pose, const Eigen::Vector2d& target,
                     double fov_half_angle_rad, double max_range_m,
                     double sigma_rad, std::mt19937_64* rng, double* bearing) {
  const double range = (target - pose.head<2>()).norm();
  if (!(range > 1e-6) || range > max_range_m) return false;
  const double h = ObserveBearing<double>(pose, target);
  if (std::abs(h) > fov_half_angle_rad) return false;
  std::normal_distribution<double> noise(0.0, sigma_rad);
  *bearing = WrapAngle(h + noise(*rng));
  return true;
}

}  // namespace splam
