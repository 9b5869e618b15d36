// LaserScan: one planar laser scan as the readers and the simulator produce
// it and the line extractor (frontend/) consumes it. Plain data; no Ceres.
//
// Frames and units: beam i has bearing bearings_rad[i] (counter-clockwise
// from the sensor's x axis) and range ranges_m[i] [m] in the SENSOR frame; the
// sensor sits at T_robot_sensor (x [m], y [m], theta [rad]) in the robot frame
// (identity for most robots; the Mines Hokuyo is 0.145 m ahead of the centre).
// A beam is a return when min_range_m <= range < max_range_m and the range is
// finite: readings at the sensor maximum mean "no return".
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace splam {

struct LaserScan {
  std::vector<double> bearings_rad;
  std::vector<double> ranges_m;
  double min_range_m = 0.02;
  double max_range_m = 8.0;
  Eigen::Vector3d T_robot_sensor = Eigen::Vector3d::Zero();

  int size() const { return static_cast<int>(ranges_m.size()); }
  bool IsReturn(int i) const {
    const double r = ranges_m[i];
    return std::isfinite(r) && r >= min_range_m && r < max_range_m;
  }
  /// Beam i's end point in the sensor frame.
  Eigen::Vector2d Point(int i) const {
    return ranges_m[i] * Eigen::Vector2d(std::cos(bearings_rad[i]),
                                         std::sin(bearings_rad[i]));
  }
};

}  // namespace splam
