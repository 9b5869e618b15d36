// Line-map pictures: a polygon world (walls, start, waypoints), and a line
// SLAM result (segment map, estimated and reference trajectories, the last
// scan overlaid at its estimated pose, true walls behind when known).
//
// Everything is in world coordinates [m]. Empty members are not drawn. The
// view fits every drawn element (walls, segments, trajectories, scan points).
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "factors/status.h"

namespace splam {

struct LineMapPicture {
  std::string title;
  std::string subtitle;
  using SegmentList = std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>;
  SegmentList true_walls;    ///< grey, behind everything.
  SegmentList map_segments;  ///< the estimated segment map.
  /// Segments of features whose observations the robust loss has mostly
  /// rejected (drawn thin and pale: not walls the estimate relies on).
  SegmentList rejected_segments;
  std::vector<Eigen::Vector2d> trajectory;            ///< estimate.
  std::vector<Eigen::Vector2d> reference_trajectory;  ///< truth / reference.
  std::vector<Eigen::Vector2d> odometry_trajectory;   ///< dead reckoning.
  std::vector<Eigen::Vector2d> scan_points;           ///< world frame.
  /// Every scan's returns at its estimated pose (thinned by the caller),
  /// light grey under everything: walls that do not line up show as a blur
  /// or a double line. Not used to fit the view (far returns would shrink
  /// the map).
  std::vector<Eigen::Vector2d> cloud_points;
  /// The returns of the first and of the last `end_scans` scans, drawn over
  /// the grey cloud in their own colours: where a loop's end meets its
  /// start, the two must lie on the same walls.
  std::vector<Eigen::Vector2d> first_scan_points;
  std::vector<Eigen::Vector2d> last_scan_points;
  int end_scans = 0;
  std::vector<Eigen::Vector2d> waypoints;
  bool has_start = false;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  int width_px = 1000;
};

/// The picture as an SVG document.
std::string RenderLineMapSvg(const LineMapPicture& picture);
/// Writes it; the error names the path.
Status WriteLineMapSvg(const std::string& path, const LineMapPicture& picture);

}  // namespace splam
