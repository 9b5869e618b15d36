// Template part of datasets/laser_simulator.h.
#pragma once

#include <algorithm>
#include <cmath>

namespace splam {

template <typename GaussianFn>
LaserScan SimulateScan(const World& world, const Eigen::Vector3d& T_w_sensor,
                       const LaserOptions& options, GaussianFn* gaussian,
                       std::vector<int>* hit_wall) {
  LaserScan scan;
  scan.max_range_m = options.max_range_m;
  scan.min_range_m = 0.0;
  scan.bearings_rad.resize(options.num_beams);
  scan.ranges_m.resize(options.num_beams);
  if (hit_wall != nullptr) hit_wall->assign(options.num_beams, -1);
  const double step =
      options.num_beams > 1
          ? (options.max_bearing_rad - options.min_bearing_rad) /
                (options.num_beams - 1)
          : 0.0;
  for (int i = 0; i < options.num_beams; ++i) {
    const double bearing = options.min_bearing_rad + step * i;
    scan.bearings_rad[i] = bearing;
    int wall = -1;
    double r =
        CastRay(world, T_w_sensor.head<2>(), T_w_sensor(2) + bearing, &wall);
    if (!(r < options.max_range_m)) {
      scan.ranges_m[i] = options.max_range_m;
      continue;
    }
    if (gaussian != nullptr) r += options.sigma_range_m * (*gaussian)();
    scan.ranges_m[i] = std::clamp(r, 0.0, options.max_range_m);
    if (hit_wall != nullptr && scan.ranges_m[i] < options.max_range_m) {
      (*hit_wall)[i] = wall;
    }
  }
  return scan;
}

}  // namespace splam
