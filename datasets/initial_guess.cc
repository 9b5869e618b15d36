#include "datasets/initial_guess.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>
#include <queue>
#include <string>
#include <unordered_map>

#include "factors/line_factor.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

std::string EdgeWhere(const Graph& graph, size_t edge_index) {
  const Edge& edge = graph.edges[edge_index];
  if (edge.source_line > 0) {
    return graph.source + ":" + std::to_string(edge.source_line);
  }
  return (graph.source.empty() ? std::string("graph") : graph.source) +
         ": edge #" + std::to_string(edge_index);
}

// Union-find with path halving; indices are positions in Graph::poses.
int FindRoot(std::vector<int>* parent, int i) {
  while ((*parent)[i] != i) {
    (*parent)[i] = (*parent)[(*parent)[i]];
    i = (*parent)[i];
  }
  return i;
}

bool KindMatches(EdgeKind edge_kind, LandmarkKind landmark_kind) {
  return (edge_kind == EdgeKind::kLine) ==
         (landmark_kind == LandmarkKind::kLine);
}

}  // namespace

Status CompleteInitialGuess(Graph* graph, InitialGuessReport* report) {
  CHECK(graph != nullptr);
  const int num_poses = static_cast<int>(graph->poses.size());
  const int num_landmarks = static_cast<int>(graph->landmarks.size());
  std::unordered_map<PoseId, int> pose_index;
  std::unordered_map<LandmarkId, int> landmark_index;
  for (int i = 0; i < num_poses; ++i) pose_index[graph->poses[i].id] = i;
  for (int i = 0; i < num_landmarks; ++i) {
    landmark_index[graph->landmarks[i].id] = i;
  }

  // Endpoints of every edge as indices; validated before anything changes.
  std::vector<int> edge_a(graph->edges.size(), -1);
  std::vector<int> edge_b(graph->edges.size(), -1);
  for (size_t e = 0; e < graph->edges.size(); ++e) {
    const Edge& edge = graph->edges[e];
    const auto a = pose_index.find(edge.pose);
    if (a == pose_index.end()) {
      return Status::Error(EdgeWhere(*graph, e) + ": edge to unknown pose id " +
                           std::to_string(edge.pose));
    }
    edge_a[e] = a->second;
    if (edge.kind == EdgeKind::kRelativePose) {
      const auto b = pose_index.find(edge.other);
      if (b == pose_index.end()) {
        return Status::Error(EdgeWhere(*graph, e) +
                             ": edge to unknown pose id " +
                             std::to_string(edge.other));
      }
      edge_b[e] = b->second;
    } else if (IsLandmarkEdge(edge.kind)) {
      const auto b = landmark_index.find(edge.other);
      if (b == landmark_index.end()) {
        return Status::Error(EdgeWhere(*graph, e) +
                             ": edge to unknown landmark id " +
                             std::to_string(edge.other));
      }
      if (!KindMatches(edge.kind, graph->landmarks[b->second].kind)) {
        return Status::Error(
            EdgeWhere(*graph, e) + ": " +
            (edge.kind == EdgeKind::kLine ? "line" : "point") +
            " observation of landmark " + std::to_string(edge.other) +
            ", which is a " +
            (graph->landmarks[b->second].kind == LandmarkKind::kLine
                 ? "line"
                 : "point"));
      }
      edge_b[e] = b->second;
    }
  }

  InitialGuessReport result;

  // Components of the relative-pose graph, numbered by their first pose.
  std::vector<int> parent(num_poses);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<std::vector<int>> incident(num_poses);  // edge indices, in order
  for (size_t e = 0; e < graph->edges.size(); ++e) {
    if (graph->edges[e].kind != EdgeKind::kRelativePose) continue;
    incident[edge_a[e]].push_back(static_cast<int>(e));
    incident[edge_b[e]].push_back(static_cast<int>(e));
    const int ra = FindRoot(&parent, edge_a[e]);
    const int rb = FindRoot(&parent, edge_b[e]);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  for (int i = 0; i < num_poses; ++i) {
    if (FindRoot(&parent, i) == i) {
      ++result.components;
      result.component_roots.push_back(graph->poses[i].id);
    }
  }

  std::vector<Eigen::Vector3d> pose_value(num_poses);
  std::vector<bool> known(num_poses, false);
  for (int i = 0; i < num_poses; ++i) {
    if (graph->poses[i].has_initial) {
      pose_value[i] = graph->poses[i].initial;
      known[i] = true;
    }
  }
  for (size_t e = 0; e < graph->edges.size(); ++e) {
    const Edge& edge = graph->edges[e];
    if (edge.kind == EdgeKind::kPosePrior && !known[edge_a[e]]) {
      pose_value[edge_a[e]] = edge.measurement;
      known[edge_a[e]] = true;
      ++result.poses_from_prior;
    }
  }

  // Prim's algorithm with the file position as the weight of an edge.
  std::priority_queue<int, std::vector<int>, std::greater<int>> frontier;
  auto expand = [&](int pose) {
    for (int e : incident[pose]) frontier.push(e);
  };
  for (int i = 0; i < num_poses; ++i) {
    if (known[i]) expand(i);
  }
  int next_unknown = 0;
  while (true) {
    while (!frontier.empty()) {
      const int e = frontier.top();
      frontier.pop();
      const int a = edge_a[e];
      const int b = edge_b[e];
      if (known[a] == known[b]) continue;
      const Eigen::Vector3d& z_ab = graph->edges[e].measurement;
      const int to = known[a] ? b : a;
      pose_value[to] = known[a] ? Compose(pose_value[a], z_ab)
                                : Compose(pose_value[b], Inverse(z_ab));
      known[to] = true;
      ++result.poses_composed;
      expand(to);
    }
    while (next_unknown < num_poses && known[next_unknown]) ++next_unknown;
    if (next_unknown == num_poses) break;
    pose_value[next_unknown] = Eigen::Vector3d::Zero();
    known[next_unknown] = true;
    ++result.components_from_origin;
    expand(next_unknown);
  }

  // Landmarks from their first observation.
  std::vector<int> first_observation(num_landmarks, -1);
  for (size_t e = 0; e < graph->edges.size(); ++e) {
    if (!IsLandmarkEdge(graph->edges[e].kind)) continue;
    if (first_observation[edge_b[e]] < 0) {
      first_observation[edge_b[e]] = static_cast<int>(e);
    }
  }
  std::vector<Eigen::Vector2d> landmark_value(num_landmarks);
  for (int l = 0; l < num_landmarks; ++l) {
    const LandmarkVertex& landmark = graph->landmarks[l];
    if (landmark.has_initial) {
      landmark_value[l] = landmark.initial;
      continue;
    }
    const int e = first_observation[l];
    if (e < 0) {
      return Status::Error(
          (graph->source.empty() ? std::string("graph") : graph->source) +
          ": landmark " + std::to_string(landmark.id) +
          " has no initial value and no observation");
    }
    const Edge& edge = graph->edges[e];
    const Eigen::Vector3d& T_w_a = pose_value[edge_a[e]];
    const Eigen::Vector2d z = edge.measurement.head<2>();
    switch (edge.kind) {
      case EdgeKind::kPoint:
        landmark_value[l] = TransformPoint(T_w_a, z);
        break;
      case EdgeKind::kRangeBearing:
        landmark_value[l] = RangeBearingToWorld(T_w_a, z(0), z(1));
        break;
      case EdgeKind::kLine:
        landmark_value[l] = LineToWorld(T_w_a, z);
        break;
      case EdgeKind::kBearing:
        landmark_value[l] = RangeBearingToWorld(T_w_a, 1.0, z(0));
        ++result.landmarks_from_bearing;
        break;
      default:
        LOG(FATAL) << "not a landmark edge";
    }
    ++result.landmarks_initialised;
  }

  for (int i = 0; i < num_poses; ++i) {
    graph->poses[i].initial = pose_value[i];
    graph->poses[i].has_initial = true;
  }
  for (int l = 0; l < num_landmarks; ++l) {
    graph->landmarks[l].initial = landmark_value[l];
    graph->landmarks[l].has_initial = true;
  }
  if (report != nullptr) *report = result;
  return Status::Ok();
}

}  // namespace splam
