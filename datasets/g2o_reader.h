// Reader for 2D pose graphs in g2o and TORO/iSAM text formats.
//
// One record per line, '#' starts a comment, blank lines are skipped:
//   VERTEX_SE2 id x y theta                      pose with initial value
//   VERTEX2    id x y theta                      (TORO spelling)
//   VERTEX_XY  id x y                            point landmark with value
//   EDGE_SE2   i j dx dy dth I11 I12 I13 I22 I23 I33   -> kRelativePose T_i_j
//   EDGE2      i j dx dy dth I11 I12 I22 I33 I13 I23   -> kRelativePose T_i_j
//   EDGE_SE2_XY i j px py I11 I12 I22            -> kPoint, (px, py) in frame i
//   EDGE_SE2_PRIOR i x y th I11 I12 I13 I22 I23 I33    -> kPosePrior T_w_i
//   FIX id [id...]                               -> Graph::fixed_poses
//   EQUIV a b                                    ignored (counted)
// The numbers after a measurement are the information matrix (not a
// covariance). g2o lists its upper triangle row by row; TORO's EDGE2 lists
// inf_xx inf_xy inf_yy inf_thth inf_xth inf_yth, i.e.
//   [I11 I12 I13; . I22 I23; . . I33] from "I11 I12 I22 I33 I13 I23".
// Source for the TORO order: borglab/gtsam gtsam/slam/dataset.cpp,
// createNoiseModel / readNoiseModel (NoiseFormatTORO, citing
// openslam.org/toro.html) and save2D, which writes EDGE2 in the same order;
// w100.graph's "1 0 1 1 0 0" is the identity only in this order.
//
// EQUIV a b (TORO: vertices a and b are the same place) is ignored, as GTSAM's
// load2D/parseLines does (it skips every tag it does not know); merging would
// change the number of poses and the meaning of the other edges. The number
// of ignored EQUIV lines is reported in G2oReadSummary.
//
// Ids: g2o has one id space for all vertices, so a pose id may not also be a
// landmark id. If the file declares any pose vertex, every edge must name
// declared poses ("edge to unknown id N"); if it declares none (manhattan.g2o),
// poses are created by the edges in order of first appearance, with
// has_initial = false. The same rule applies to VERTEX_XY and landmarks.
// Vertices and edges may come in any order.
//
// Errors name "file:line:" and what was expected: truncated lines, trailing
// garbage, non-numbers, NaN/Inf, information that is not symmetric positive
// definite, unknown tags, unknown ids, duplicate vertex ids, self-edges and
// an input without any vertex or edge. On error *graph is left untouched.
#pragma once

#include <istream>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct G2oReadSummary {
  int equiv_ignored = 0;  ///< EQUIV lines, which are not used.
};

/// Reads a g2o/TORO 2D file. `summary` may be null.
Status ReadG2o(const std::string& path, Graph* graph,
               G2oReadSummary* summary = nullptr);

/// As ReadG2o, from a stream; `source_name` prefixes error messages and
/// becomes Graph::source.
Status ParseG2o(std::istream& in, const std::string& source_name, Graph* graph,
                G2oReadSummary* summary = nullptr);

}  // namespace splam
