#include "datasets/target_scenario.h"

#include <cmath>

#include "factors/bearing_factor.h"
#include "factors/se2.h"

namespace splam {

TargetScenario2d MakeTargetScenario2d(const TargetScenario2dOptions& options,
                                      uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double a = options.area_m;
  TargetScenario2d s;
  while (static_cast<int>(s.targets.size()) < options.targets) {
    const Eigen::Vector2d t(a * (0.25 + 0.5 * unit(rng)),
                            a * (0.25 + 0.5 * unit(rng)));
    bool ok = true;
    for (const Eigen::Vector2d& o : s.targets) ok &= (o - t).norm() >= 6.0;
    if (ok) s.targets.push_back(t);
  }
  for (const Eigen::Vector2d& t : s.targets) {
    const Eigen::Matrix2d R = Rotation2(kPi * unit(rng));
    const Eigen::Vector2d sd(options.prior_sigma_major_m,
                             options.prior_sigma_minor_m);
    const Eigen::Matrix2d cov =
        R * sd.cwiseProduct(sd).asDiagonal() * R.transpose();
    s.prior_covariances.push_back(cov);
    s.prior_means.push_back(
        t + R * sd.cwiseProduct(Eigen::Vector2d(n01(rng), n01(rng))));
  }
  const Eigen::Vector2d centre(a / 2, a / 2);
  while (static_cast<int>(s.robot_start.size()) < options.robots) {
    if (options.clustered_start && !s.robot_start.empty()) {
      const Eigen::Vector3d& first = s.robot_start.front();
      const double k = static_cast<double>(s.robot_start.size());
      s.robot_start.emplace_back(first.x() - 1.5 * k * std::sin(first.z()),
                                 first.y() + 1.5 * k * std::cos(first.z()),
                                 first.z());
      continue;
    }
    // A point on a border strip 0..3 m wide.
    const double along = a * unit(rng), depth = 3.0 * unit(rng);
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
    for (const Eigen::Vector2d& t : s.targets) ok &= (p - t).norm() >= 8.0;
    if (!ok) continue;
    const Eigen::Vector2d in = centre - p;
    const double heading =
        WrapAngle(std::atan2(in.y(), in.x()) + 0.8 * (unit(rng) - 0.5));
    s.robot_start.emplace_back(p.x(), p.y(), heading);
  }
  return s;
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
