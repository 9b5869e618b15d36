// Corrupting a pose graph with false loop closures, for outlier-rejection
// experiments (issue: robust losses and outlier loop closures).
#pragma once

#include <cstdint>
#include <vector>

#include "factors/graph.h"
#include "factors/status.h"

namespace splam {

struct FalseLoopClosureOptions {
  /// How many to add, as a fraction of the graph's loop closures (relative
  /// poses between poses that are not adjacent in pose order), rounded.
  double fraction_of_loop_closures = 0.05;
  uint32_t seed = 1;
  /// The false measurement's translation is uniform in +-max_translation_m
  /// on each axis, its rotation uniform in (-pi, pi].
  double max_translation_m = 10.0;
};

/// Appends false loop closures to `graph`: each joins two distinct poses,
/// drawn uniformly, that are not adjacent in pose order; its measurement is
/// random (see the options) and its information is copied from a true loop
/// closure drawn uniformly, so that nothing but the residual tells them apart.
/// `added` (optional) receives the indices of the new edges in graph->edges.
/// Errors: a graph with no loop closure or fewer than 3 poses, bad options.
Status AddFalseLoopClosures(const FalseLoopClosureOptions& options,
                            Graph* graph, std::vector<size_t>* added);

}  // namespace splam
