// Writes a Graph and an Estimate as a g2o 2D file that ReadG2o reads back to
// the same graph (with the estimate as the vertices' initial values).
//
//   VERTEX_SE2 id x y theta          every pose, in Graph::poses order
//   VERTEX_XY  id x y                every point landmark
//   FIX id                           every Graph::fixed_poses entry
//   EDGE_SE2 / EDGE_SE2_XY / EDGE_SE2_PRIOR   with measurement and the upper
//                                    triangle of the information, row by row
// Numbers are written with 17 significant digits (exact round trip).
//
// g2o has no 2D tag for range-bearing, bearing-only or line observations, nor
// for line landmarks: those edges and landmarks are not written. They are
// counted in G2oWriteSummary and in a comment at the top of the file, so the
// loss is never silent.
//
// Errors: an unwritable path, a pose or point landmark without a value in
// `estimate`, a pose id that is also a point-landmark id (g2o has one id
// space), a non-finite value.
#pragma once

#include <ostream>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct G2oWriteSummary {
  int edges_skipped = 0;      ///< kRangeBearing, kBearing and kLine edges.
  int landmarks_skipped = 0;  ///< line landmarks.
};

/// Writes `graph` with the values of `estimate` to `path`. `summary` may be
/// null.
Status WriteG2o(const std::string& path, const Graph& graph,
                const Estimate& estimate, G2oWriteSummary* summary = nullptr);

/// As WriteG2o, to a stream; `name` is used in error messages.
Status WriteG2o(std::ostream& out, const std::string& name, const Graph& graph,
                const Estimate& estimate, G2oWriteSummary* summary = nullptr);

}  // namespace splam
