// Reader for Roh's angulation dataset (shared/datasets/roh_angulation, from
// sunglok/TriangulationToolbox, BSD-2; H. C. Roh, KAIST MS thesis 2010): a
// rotating IR bearing sensor at 9 known positions observing 4 beacons.
//
//   landmark.csv          one "x, y" [m] per beacon
//   (Xx.x,Yy.y).csv       rows of one bearing [deg] per beacon, measured in
//                         the sensor frame; the sensor sits at (x.x, y.y)
//                         facing +y (heading +90 deg), counter-clockwise:
//                         bearing = atan2(dy, dx) - 90 deg = ObserveBearing.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

struct RohAngulationPosition {
  std::string file;
  Eigen::Vector3d sensor_pose = Eigen::Vector3d::Zero();  ///< (x, y, pi/2)
  /// [sample][beacon] bearing [rad], wrapped to (-pi, pi].
  std::vector<std::vector<double>> bearings_rad;
};

struct RohAngulationDataset {
  std::vector<Eigen::Vector2d> beacons;          ///< ground truth [m]
  std::vector<RohAngulationPosition> positions;  ///< sorted by file name
};

/// Reads landmark.csv and every "(X..,Y..).csv" in `directory`. Errors name
/// file:line and what was expected (a row with one finite number per beacon,
/// a file name with the position).
Status ReadRohAngulation(const std::string& directory,
                         RohAngulationDataset* dataset);

}  // namespace splam
