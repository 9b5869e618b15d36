// WriteMapSvg: one picture of a SLAM result — the estimated trajectory, the
// initial guess behind it, loop closures, point landmarks with their 3-sigma
// covariance ellipses, start/end markers, a legend and a scale bar.
//
// Conventions: the trajectory follows graph.poses order (estimate.poses in id
// order when graph.poses is empty); a pose missing from the estimate breaks
// the line. A loop closure is a kRelativePose edge between poses that are not
// neighbours in that order; an odometry edge is one between neighbours. Only
// point landmarks (LandmarkKind::kPoint, or ids the graph does not list) are
// drawn; line landmarks (alpha, d) are not points and are left out.
//
// The view fits the estimate (poses and landmarks). The initial guess is
// included too unless its extent is more than 5x the estimate's (composed
// odometry that drifted far away): then it simply runs off the picture.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct MapSvgOptions {
  std::string title;  ///< defaults to graph.source when empty.
  bool draw_odometry_edges = false;
  bool draw_loop_closures = true;
  int width_px = 1000;  ///< in [100, 100000].
  double covariance_sigma = 3.0;

  std::string estimate_colour = "#1f77b4";
  std::string initial_colour = "#9a9a9a";
  std::string odometry_colour = "#8c564b";
  std::string loop_closure_colour = "#d62728";
  std::string landmark_colour = "#ff7f0e";
  std::string ellipse_colour = "#e6550d";
  std::string start_colour = "#2ca02c";
  std::string end_colour = "#9467bd";

  bool IsValid(std::string* error) const;
};

/// Writes the picture to `path`; an error (naming the path) if the options
/// are invalid or the file cannot be written. `initial` and
/// `landmark_covariances` [m^2] may be null. Covariances that are not finite
/// and SPD are skipped.
Status WriteMapSvg(
    const std::string& path, const Graph& graph, const Estimate* initial,
    const Estimate& estimate,
    const std::map<LandmarkId, Eigen::Matrix2d>* landmark_covariances,
    const MapSvgOptions& options);

/// The same picture as an SVG document (for tests and embedding).
Status RenderMapSvg(
    const Graph& graph, const Estimate* initial, const Estimate& estimate,
    const std::map<LandmarkId, Eigen::Matrix2d>* landmark_covariances,
    const MapSvgOptions& options, std::string* svg);

}  // namespace splam
