// Correlative scan matching: the relative pose T_a_b between two laser scans
// found by exhaustive search over a window around a guess, for guesses too
// far off for ICP (frontend/scan_matcher.h converges within about its 0.5 m
// correspondence gate and a few degrees; a loop that drifted metres needs a
// global search). Olson, "Real-time correlative scan matching", ICRA 2009,
// with his two-level branch and bound.
//
// Frames as frontend/scan_matcher.h: p_a = R(theta) p_b + t, each scan's
// beams moved into its robot frame with LaserScan::T_robot_sensor.
//
// Algorithm:
//   1. scan a becomes a likelihood field on a grid of resolution_m: each
//      cell holds max over a's returns of exp(-d^2 / (2 sigma_m^2)), d the
//      distance from the cell centre (max, not sum, so a densely sampled wall
//      does not outweigh a sparse one). A second, coarse field holds in cell
//      (i, j) the maximum of the fine cells (i .. i + K - 1, j .. j + K - 1),
//      K = coarse_factor, so a coarse lookup bounds K x K fine translations;
//   2. scan b's returns are thinned to one per thinning_m cell (then to at
//      most max_points, evenly); the score of a pose is the mean field value
//      at b's transformed points, in [0, 1] (1: every point on a return of a);
//   3. rotations theta_guess + m * angular_step for |m * step| <=
//      window_theta_rad, the step resolution_m / (the farthest point of b)
//      capped at max_angular_step_rad (the farthest point then moves at most
//      one cell per step) and floored at min_angular_step_rad (beyond the
//      floor the peak is found on a coarser angular grid, which the ICP
//      refinement that follows absorbs); translations t_guess + resolution_m *
//      (i, j) for |i|, |j| <= window_xy_m / resolution_m. Every rotation and
//      coarse translation is bounded with the coarse field; the bounds are
//      visited best first and a block's K x K fine translations are scored only
//      while its bound exceeds the best fine score found so far. The result is
//      the exact maximum of the fine score over the whole window;
//   4. ambiguity: second_score is the best fine score at least
//      exclusion_m away in translation or exclusion_rad in rotation from the
//      best (the same bound-pruned search, restricted). A corridor, where
//      sliding along the walls changes nothing, gives a ratio
//      second_score / score near 1; callers reject such matches.
// The result is a guess for ICP (frontend/scan_matcher.h), which supplies
// the accuracy and the covariance: the search itself is only as exact as
// its grid.
//
// Bad input (an empty scan, bearings and ranges of different lengths, a NaN
// bearing or range, a non-finite guess or sensor pose, invalid options, a
// search that would exceed max_cells) is a Status error; a scan b without
// returns gives score 0, points 0.
#pragma once

#include <Eigen/Core>
#include <string>

#include "factors/laser_scan.h"
#include "factors/status.h"

namespace splam {

struct CorrelativeMatcherOptions {
  double window_xy_m = 3.0;        ///< half-width of the translation search.
  double window_theta_rad = 0.35;  ///< half-width of the rotation search.
  double resolution_m = 0.05;      ///< fine grid cell and translation step.
  double sigma_m = 0.05;           ///< likelihood field kernel.
  int coarse_factor = 4;           ///< K: coarse cell = K fine cells.
  double max_angular_step_rad = 0.0175;
  double min_angular_step_rad = 0.0087;
  double thinning_m = 0.1;
  int max_points = 300;
  double exclusion_m = 0.5;
  double exclusion_rad = 0.17;
  /// Refuses a search whose fine field (held three times: fine, row
  /// maximum, coarse), rotated points or coarse blocks exceed this many
  /// entries (memory and time).
  long max_cells = 16L * 1000 * 1000;

  bool IsValid(std::string* error) const;
};

struct CorrelativeMatchResult {
  Eigen::Vector3d T_a_b = Eigen::Vector3d::Zero();
  double score = 0.0;         ///< mean likelihood of b's points at T_a_b.
  double second_score = 0.0;  ///< best score outside the exclusion zone.
  int points = 0;             ///< b's points after thinning.
  long fine_evaluations = 0;  ///< fine translations scored (cost).
  long rotations = 0;
};

/// Best T_a_b within the window around T_a_b_guess (file comment).
Status CorrelativeMatch(const LaserScan& scan_a, const LaserScan& scan_b,
                        const Eigen::Vector3d& T_a_b_guess,
                        const CorrelativeMatcherOptions& options,
                        CorrelativeMatchResult* result);

}  // namespace splam
