#include "datasets/outliers.h"

#include <cmath>
#include <cstdlib>
#include <string>
#include <unordered_map>

#include "factors/angle.h"
#include "factors/random.h"

namespace splam {

Status AddFalseLoopClosures(const FalseLoopClosureOptions& options,
                            Graph* graph, std::vector<size_t>* added) {
  if (!(options.fraction_of_loop_closures >= 0.0) ||
      !std::isfinite(options.fraction_of_loop_closures)) {
    return Status::Error("false loop closures: the fraction must be >= 0");
  }
  if (!(options.max_translation_m > 0.0) ||
      !std::isfinite(options.max_translation_m)) {
    return Status::Error("false loop closures: max_translation_m must be > 0");
  }
  const int n = static_cast<int>(graph->poses.size());
  if (n < 3) {
    return Status::Error(graph->source +
                         ": false loop closures need at least 3 poses");
  }
  std::unordered_map<PoseId, int> order;
  for (int i = 0; i < n; ++i) order[graph->poses[i].id] = i;
  std::vector<const Edge*> loops;
  for (const Edge& e : graph->edges) {
    if (e.kind != EdgeKind::kRelativePose) continue;
    auto a = order.find(e.pose);
    auto b = order.find(e.other);
    if (a == order.end() || b == order.end()) continue;
    if (std::abs(a->second - b->second) != 1) loops.push_back(&e);
  }
  if (loops.empty()) {
    return Status::Error(graph->source +
                         ": has no loop closure to copy an information from");
  }
  const int count = static_cast<int>(
      std::lround(options.fraction_of_loop_closures * loops.size()));
  Rng pairs(options.seed, 1);
  Rng values(options.seed, 2);
  std::vector<Edge> fresh;
  fresh.reserve(count);
  for (int k = 0; k < count; ++k) {
    int a = 0;
    int b = 0;
    do {
      a = static_cast<int>(pairs.UniformIndex(n));
      b = static_cast<int>(pairs.UniformIndex(n));
    } while (std::abs(a - b) <= 1);
    Edge e;
    e.kind = EdgeKind::kRelativePose;
    e.pose = graph->poses[a].id;
    e.other = graph->poses[b].id;
    const double t = options.max_translation_m;
    e.measurement =
        Eigen::Vector3d(values.Uniform(-t, t), values.Uniform(-t, t),
                        WrapAngle(values.Uniform(-kPi, kPi)));
    e.information = loops[pairs.UniformIndex(loops.size())]->information;
    e.source_line = 0;
    fresh.push_back(e);
  }
  if (added != nullptr) added->clear();
  for (const Edge& e : fresh) {
    if (added != nullptr) added->push_back(graph->edges.size());
    graph->edges.push_back(e);
  }
  return Status::Ok();
}

}  // namespace splam
