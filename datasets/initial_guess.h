// Completes the initial guess of a Graph: every pose and landmark without an
// initial value (has_initial == false) gets one, so that a solver can start.
//
// Poses: a spanning forest over the kRelativePose edges, used in both
// directions (T_w_b = T_w_a * z_ab, T_w_a = T_w_b * z_ab^-1). It is grown
// like Prim's algorithm with the edge's position in the file as its weight,
// so the earliest edge that reaches a new pose is used: on a file written in
// time order that is composed odometry, not loop closures. Poses that have an
// initial value are kept and are the starting points; a pose without one but
// with a kPosePrior edge starts from its first prior. A connected component
// without any starting point is started at the origin from its first pose (in
// Graph::poses order), so a graph whose odometry chain is broken still loads.
//
// Components are those of the relative-pose graph only: landmark
// observations and priors do not join them. A solver that fixes the gauge per
// component can use component_roots; two components that see the same
// landmarks are one component of the full problem.
//
// Landmarks: from their first observation in file order: kPoint via
// TransformPoint, kRangeBearing via RangeBearingToWorld, kLine via LineToWorld.
// A bearing has no range: a kBearing landmark is put 1 m along its first
// bearing and counted in landmarks_from_bearing (a poor guess; triangulate if
// the solver needs better).
//
// Errors (the graph is left untouched): an edge naming an unknown pose or
// landmark, an edge whose kind does not match its landmark's kind, a landmark
// without initial value and without any observation. Deterministic.
#pragma once

#include <vector>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct InitialGuessReport {
  /// Connected components of the relative-pose graph.
  int components = 0;
  /// Poses that got their value by composing relative-pose edges.
  int poses_composed = 0;
  /// Landmarks that got their value from their first observation.
  int landmarks_initialised = 0;
  /// Components without any initial value or prior, started at the origin.
  int components_from_origin = 0;
  /// Poses without initial value that were set from their first kPosePrior.
  int poses_from_prior = 0;
  /// Of landmarks_initialised: bearing-only, put 1 m along the bearing.
  int landmarks_from_bearing = 0;
  /// The first pose (in Graph::poses order) of each component.
  std::vector<PoseId> component_roots;
};

/// Fills in every missing initial value. `report` may be null.
Status CompleteInitialGuess(Graph* graph, InitialGuessReport* report);

}  // namespace splam
