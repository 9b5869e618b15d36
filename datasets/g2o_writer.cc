#include "datasets/g2o_writer.h"

#include <fstream>
#include <locale>
#include <sstream>
#include <unordered_map>

#include "datasets/internal/text_parser.h"

namespace splam {
namespace {

enum class Vertex { kPose, kPoint };

// Checks everything before writing, so that a bad input never leaves half a
// file behind.
Status Validate(const std::string& name, const Graph& graph,
                const Estimate& estimate) {
  std::unordered_map<int64_t, Vertex> vertices;
  for (const PoseVertex& pose : graph.poses) {
    const auto it = estimate.poses.find(pose.id);
    if (it == estimate.poses.end()) {
      return Status::Error(name + ": the estimate has no value for pose " +
                           std::to_string(pose.id));
    }
    if (!it->second.allFinite()) {
      return Status::Error(name + ": the estimate of pose " +
                           std::to_string(pose.id) + " is not finite");
    }
    vertices.emplace(pose.id, Vertex::kPose);
  }
  for (const LandmarkVertex& landmark : graph.landmarks) {
    if (landmark.kind != LandmarkKind::kPoint) continue;
    const auto it = estimate.landmarks.find(landmark.id);
    if (it == estimate.landmarks.end()) {
      return Status::Error(name + ": the estimate has no value for landmark " +
                           std::to_string(landmark.id));
    }
    if (!it->second.allFinite()) {
      return Status::Error(name + ": the estimate of landmark " +
                           std::to_string(landmark.id) + " is not finite");
    }
    if (!vertices.emplace(landmark.id, Vertex::kPoint).second) {
      return Status::Error(name + ": id " + std::to_string(landmark.id) +
                           " is both a pose and a point landmark, but g2o has "
                           "one id space");
    }
  }
  auto check = [&](int64_t id, Vertex expected, size_t edge_index) {
    const auto it = vertices.find(id);
    if (it != vertices.end() && it->second == expected) return Status::Ok();
    return Status::Error(
        name + ": edge #" + std::to_string(edge_index) + " names " +
        (expected == Vertex::kPose ? "pose " : "point landmark ") +
        std::to_string(id) + ", which is not in the graph");
  };
  for (size_t e = 0; e < graph.edges.size(); ++e) {
    const Edge& edge = graph.edges[e];
    Status s = Status::Ok();
    switch (edge.kind) {
      case EdgeKind::kRelativePose:
        s = check(edge.pose, Vertex::kPose, e);
        if (s.ok()) s = check(edge.other, Vertex::kPose, e);
        break;
      case EdgeKind::kPosePrior:
        s = check(edge.pose, Vertex::kPose, e);
        break;
      case EdgeKind::kPoint:
        s = check(edge.pose, Vertex::kPose, e);
        if (s.ok()) s = check(edge.other, Vertex::kPoint, e);
        break;
      default:
        break;
    }
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

void WriteUpper(std::ostream& out, const Eigen::Matrix3d& m, int n) {
  for (int r = 0; r < n; ++r) {
    for (int c = r; c < n; ++c) out << ' ' << m(r, c);
  }
}

}  // namespace

Status WriteG2o(std::ostream& out, const std::string& name, const Graph& graph,
                const Estimate& estimate, G2oWriteSummary* summary) {
  const Status valid = Validate(name, graph, estimate);
  if (!valid.ok()) return valid;

  G2oWriteSummary counts;
  for (const Edge& edge : graph.edges) {
    if (edge.kind == EdgeKind::kRangeBearing ||
        edge.kind == EdgeKind::kBearing || edge.kind == EdgeKind::kLine) {
      ++counts.edges_skipped;
    }
  }
  for (const LandmarkVertex& landmark : graph.landmarks) {
    if (landmark.kind != LandmarkKind::kPoint) ++counts.landmarks_skipped;
  }

  std::ostringstream text;
  text.imbue(std::locale::classic());
  text.precision(17);
  text << "# splam g2o export";
  if (!graph.source.empty()) text << " of " << graph.source;
  text << '\n';
  if (counts.edges_skipped > 0 || counts.landmarks_skipped > 0) {
    text << "# not written (no g2o 2D tag): " << counts.edges_skipped
         << " range-bearing/bearing/line edges, " << counts.landmarks_skipped
         << " line landmarks\n";
  }
  for (const PoseVertex& pose : graph.poses) {
    const Eigen::Vector3d& x = estimate.poses.at(pose.id);
    text << "VERTEX_SE2 " << pose.id << ' ' << x(0) << ' ' << x(1) << ' '
         << x(2) << '\n';
  }
  for (const LandmarkVertex& landmark : graph.landmarks) {
    if (landmark.kind != LandmarkKind::kPoint) continue;
    const Eigen::Vector2d& p = estimate.landmarks.at(landmark.id);
    text << "VERTEX_XY " << landmark.id << ' ' << p(0) << ' ' << p(1) << '\n';
  }
  for (PoseId id : graph.fixed_poses) text << "FIX " << id << '\n';
  for (const Edge& edge : graph.edges) {
    const Eigen::Vector3d& z = edge.measurement;
    switch (edge.kind) {
      case EdgeKind::kRelativePose:
        text << "EDGE_SE2 " << edge.pose << ' ' << edge.other << ' ' << z(0)
             << ' ' << z(1) << ' ' << z(2);
        WriteUpper(text, edge.information, 3);
        text << '\n';
        break;
      case EdgeKind::kPosePrior:
        text << "EDGE_SE2_PRIOR " << edge.pose << ' ' << z(0) << ' ' << z(1)
             << ' ' << z(2);
        WriteUpper(text, edge.information, 3);
        text << '\n';
        break;
      case EdgeKind::kPoint:
        text << "EDGE_SE2_XY " << edge.pose << ' ' << edge.other << ' ' << z(0)
             << ' ' << z(1);
        WriteUpper(text, edge.information, 2);
        text << '\n';
        break;
      default:
        break;
    }
  }
  out << text.str();
  if (!out) return Status::Error(name + ": write error");
  if (summary != nullptr) *summary = counts;
  return Status::Ok();
}

Status WriteG2o(const std::string& path, const Graph& graph,
                const Estimate& estimate, G2oWriteSummary* summary) {
  // Validated before the file is opened, so a bad input leaves no file.
  Status s = Validate(path, graph, estimate);
  if (!s.ok()) return s;
  std::ofstream out;
  s = internal::OpenForWriting(path, &out);
  if (!s.ok()) return s;
  s = WriteG2o(out, path, graph, estimate, summary);
  const Status finished = internal::FinishWriting(path, &out);
  return s.ok() ? finished : s;
}

}  // namespace splam
