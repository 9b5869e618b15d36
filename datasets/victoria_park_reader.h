// Reader for the processed Victoria Park file of borglab/gtsam
// (examples/Data/victoria_park.txt; Nebot/Guivant's tree data set).
//
// One record per line, '#' starts a comment, blank lines are skipped:
//   ODOMETRY i j dx dy dth c_xx c_xy c_xth c_yy c_yth c_thth
//       -> kRelativePose T_i_j; the six numbers are the upper triangle of a
//          COVARIANCE (row by row), stored as its inverse (information).
//   LANDMARK i j x y c_xx c_xy c_yy
//       -> kPoint: landmark j at (x, y) in the frame of pose i, covariance.
// The file has no vertices: poses and landmarks are created in order of first
// appearance with has_initial = false (see CompleteInitialGuess). Pose and
// landmark ids share one integer space in this format, so an id used as both
// is an error.
//
// Unlike GTSAM's load2D, which turns LANDMARK into bearing-range with a
// heuristic noise model, the Cartesian measurement and its covariance are
// kept as they are.
//
// Errors name "file:line:" and what was expected (truncated lines, trailing
// garbage, non-numbers, NaN/Inf, covariances that are not symmetric positive
// definite, unknown tags, self-edges, pose/landmark id clashes, no record).
// On error *graph is left untouched.
#pragma once

#include <istream>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

Status ReadVictoriaPark(const std::string& path, Graph* graph);

/// As ReadVictoriaPark, from a stream; `source_name` prefixes error messages
/// and becomes Graph::source.
Status ParseVictoriaPark(std::istream& in, const std::string& source_name,
                         Graph* graph);

}  // namespace splam
