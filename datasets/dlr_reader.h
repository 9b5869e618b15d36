// Reader for the DLR Spatial Cognition landmark data set (Udo Frese,
// DLR / Univ. Bremen; file map.circles as shipped with OpenSLAM's SLoM):
//   STEP <image> dX dY dPhi cXX cXY cYY cXPhi cYPhi cPhiPhi
//       odometry: the pose after moving in the frame before moving, with
//       its covariance (note the order of the six entries);
//   LANDMARK_C pX pY quality cXX cXY cYY ID [ID ...]
//       a circular landmark in the robot frame after the previous STEP, with
//       its covariance; ID -1 = not associated.
// '#' starts a comment; CRLF line endings are accepted.
//
// Frames: the DLR robot frame has -Y forward and X to the right; splam's has
// x forward and y to the left. The map (x_s, y_s) = (-Y, -X) is a reflection,
// so rotations change sign: dPhi_s = -dPhi, and covariances transform with
// J = diag([[0, -1], [-1, 0]], -1). (That the reflection, not a rotation, is
// right is checked against the data: the landmark residuals of the batch
// optimum: mean NIS 1.27 (2 DOF) with it, 6.04 with dPhi unflipped, over
// the first 300 steps; tests/datasets/dlr_reader_test.)
//
// Output Graph: pose 0 at the origin (has_initial), pose i after STEP i,
// kRelativePose edges with RelativePoseFactorInformation of the covariance,
// kPoint edges (robot-frame x, y) to landmark ID (known association).
// Observations with ID -1 are dropped (counted); with several IDs the first
// is used (counted). Errors name "file:line". On error *graph is untouched.
#pragma once

#include <istream>
#include <string>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct DlrReadReport {
  int steps = 0;
  int observations = 0;
  int unassociated_dropped = 0;
  int multiple_ids = 0;
};

Status ReadDlrSpatialCognition(const std::string& path, Graph* graph,
                               DlrReadReport* report = nullptr);
Status ParseDlrSpatialCognition(std::istream& in, const std::string& source,
                                Graph* graph, DlrReadReport* report = nullptr);

/// True if the first record of `path` is a STEP line.
bool LooksLikeDlrSpatialCognition(const std::string& path);

}  // namespace splam
