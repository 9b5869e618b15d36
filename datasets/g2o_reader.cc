#include "datasets/g2o_reader.h"

#include <glog/logging.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "datasets/internal/text_parser.h"
#include "factors/noise.h"

namespace splam {
namespace {

using internal::ParseFields;
using internal::Where;

struct IdUse {
  bool is_pose = true;
  bool declared = false;  ///< by a vertex line (else created by an edge).
  int line = 0;
};

Eigen::Matrix3d SymmetricFromUpper(double i11, double i12, double i13,
                                   double i22, double i23, double i33) {
  Eigen::Matrix3d m;
  m << i11, i12, i13, i12, i22, i23, i13, i23, i33;
  return m;
}

class G2oParser {
 public:
  explicit G2oParser(const std::string& source) : source_(source) {
    graph_.source = source;
  }

  Status ParseLine(const std::vector<std::string_view>& tokens, int line);
  Status Finish(int last_line);

  Graph* graph() { return &graph_; }
  const G2oReadSummary& summary() const { return summary_; }

 private:
  Status DeclareVertex(int64_t id, bool is_pose, int line);
  Status ParseRelativePose(const std::vector<std::string_view>& tokens,
                           bool toro_order, int line);
  Status Resolve(int64_t id, bool as_pose, int line);

  std::string source_;
  Graph graph_;
  G2oReadSummary summary_;
  std::unordered_map<int64_t, IdUse> ids_;
  bool any_pose_vertex_ = false;
  bool any_landmark_vertex_ = false;
  std::vector<std::pair<int64_t, int>> fixes_;  ///< (id, line).
};

Status G2oParser::DeclareVertex(int64_t id, bool is_pose, int line) {
  const auto it = ids_.find(id);
  if (it != ids_.end()) {
    return Status::Error(Where(source_, line) + ": duplicate vertex id " +
                         std::to_string(id) + " (first declared at line " +
                         std::to_string(it->second.line) + ")");
  }
  ids_.emplace(id, IdUse{is_pose, true, line});
  (is_pose ? any_pose_vertex_ : any_landmark_vertex_) = true;
  return Status::Ok();
}

Status G2oParser::ParseRelativePose(const std::vector<std::string_view>& tokens,
                                    bool toro_order, int line) {
  const std::string where = Where(source_, line);
  int64_t ids[2];
  double v[9];
  const Status s = toro_order ? ParseFields(where, tokens,
                                            {"i", "j", "dx", "dy", "dth", "I11",
                                             "I12", "I22", "I33", "I13", "I23"},
                                            2, ids, v)
                              : ParseFields(where, tokens,
                                            {"i", "j", "dx", "dy", "dth", "I11",
                                             "I12", "I13", "I22", "I23", "I33"},
                                            2, ids, v);
  if (!s.ok()) return s;
  const std::string tag(tokens[0]);
  if (ids[0] == ids[1]) {
    return Status::Error(where + ": self-edge: " + tag + " from id " +
                         std::to_string(ids[0]) + " to itself");
  }
  Edge edge;
  edge.kind = EdgeKind::kRelativePose;
  edge.pose = ids[0];
  edge.other = ids[1];
  edge.measurement = Eigen::Vector3d(v[0], v[1], v[2]);
  edge.information =
      toro_order ? SymmetricFromUpper(v[3], v[4], v[7], v[5], v[8], v[6])
                 : SymmetricFromUpper(v[3], v[4], v[5], v[6], v[7], v[8]);
  edge.source_line = line;
  const Status spd = ValidateSpd<3>(edge.information, "information");
  if (!spd.ok()) return Status::Error(where + ": " + tag + " " + spd.message());
  graph_.edges.push_back(edge);
  return Status::Ok();
}

Status G2oParser::ParseLine(const std::vector<std::string_view>& tokens,
                            int line) {
  const std::string where = Where(source_, line);
  const std::string_view tag = tokens[0];
  int64_t ids[2];
  double v[9];
  if (tag == "VERTEX_SE2" || tag == "VERTEX2") {
    Status s = ParseFields(where, tokens, {"id", "x", "y", "theta"}, 1, ids, v);
    if (s.ok()) s = DeclareVertex(ids[0], /*is_pose=*/true, line);
    if (!s.ok()) return s;
    PoseVertex pose;
    pose.id = ids[0];
    pose.has_initial = true;
    pose.initial = Eigen::Vector3d(v[0], v[1], v[2]);
    graph_.poses.push_back(pose);
    return Status::Ok();
  }
  if (tag == "VERTEX_XY") {
    Status s = ParseFields(where, tokens, {"id", "x", "y"}, 1, ids, v);
    if (s.ok()) s = DeclareVertex(ids[0], /*is_pose=*/false, line);
    if (!s.ok()) return s;
    LandmarkVertex landmark;
    landmark.id = ids[0];
    landmark.kind = LandmarkKind::kPoint;
    landmark.has_initial = true;
    landmark.initial = Eigen::Vector2d(v[0], v[1]);
    graph_.landmarks.push_back(landmark);
    return Status::Ok();
  }
  if (tag == "EDGE_SE2") return ParseRelativePose(tokens, false, line);
  if (tag == "EDGE2") return ParseRelativePose(tokens, true, line);
  if (tag == "EDGE_SE2_XY") {
    const Status s = ParseFields(
        where, tokens, {"i", "j", "px", "py", "I11", "I12", "I22"}, 2, ids, v);
    if (!s.ok()) return s;
    if (ids[0] == ids[1]) {
      return Status::Error(where + ": self-edge: EDGE_SE2_XY from id " +
                           std::to_string(ids[0]) + " to itself");
    }
    Edge edge;
    edge.kind = EdgeKind::kPoint;
    edge.pose = ids[0];
    edge.other = ids[1];
    edge.measurement = Eigen::Vector3d(v[0], v[1], 0.0);
    Eigen::Matrix2d information;
    information << v[2], v[3], v[3], v[4];
    const Status spd = ValidateSpd<2>(information, "information");
    if (!spd.ok()) {
      return Status::Error(where + ": EDGE_SE2_XY " + spd.message());
    }
    edge.information.topLeftCorner<2, 2>() = information;
    edge.source_line = line;
    graph_.edges.push_back(edge);
    return Status::Ok();
  }
  if (tag == "EDGE_SE2_PRIOR") {
    const Status s = ParseFields(
        where, tokens,
        {"id", "x", "y", "theta", "I11", "I12", "I13", "I22", "I23", "I33"}, 1,
        ids, v);
    if (!s.ok()) return s;
    Edge edge;
    edge.kind = EdgeKind::kPosePrior;
    edge.pose = ids[0];
    edge.other = 0;
    edge.measurement = Eigen::Vector3d(v[0], v[1], v[2]);
    edge.information = SymmetricFromUpper(v[3], v[4], v[5], v[6], v[7], v[8]);
    edge.source_line = line;
    const Status spd = ValidateSpd<3>(edge.information, "information");
    if (!spd.ok()) {
      return Status::Error(where + ": EDGE_SE2_PRIOR " + spd.message());
    }
    graph_.edges.push_back(edge);
    return Status::Ok();
  }
  if (tag == "FIX") {
    std::vector<int64_t> fixed;
    const Status s = internal::ParseIdList(where, tokens, &fixed);
    if (!s.ok()) return s;
    for (int64_t id : fixed) fixes_.emplace_back(id, line);
    return Status::Ok();
  }
  if (tag == "EQUIV") {
    const Status s = ParseFields(where, tokens, {"a", "b"}, 2, ids, v);
    if (!s.ok()) return s;
    ++summary_.equiv_ignored;
    return Status::Ok();
  }
  return Status::Error(
      where + ": unknown tag " + internal::Quote(tag) +
      " (expected VERTEX_SE2, VERTEX2, VERTEX_XY, EDGE_SE2, EDGE2, "
      "EDGE_SE2_XY, EDGE_SE2_PRIOR, FIX or EQUIV)");
}

Status G2oParser::Resolve(int64_t id, bool as_pose, int line) {
  const char* kind = as_pose ? "pose" : "landmark";
  const auto it = ids_.find(id);
  if (it != ids_.end()) {
    if (it->second.is_pose == as_pose) return Status::Ok();
    return Status::Error(
        Where(source_, line) + ": id " + std::to_string(id) + " is used as a " +
        kind + " here but is a " + (it->second.is_pose ? "pose" : "landmark") +
        (it->second.declared ? " (declared at line "
                             : " (first used at line ") +
        std::to_string(it->second.line) + "); g2o has one id space");
  }
  if (as_pose ? any_pose_vertex_ : any_landmark_vertex_) {
    return Status::Error(Where(source_, line) + ": edge to unknown id " +
                         std::to_string(id) + " (no " +
                         (as_pose ? "VERTEX_SE2/VERTEX2" : "VERTEX_XY") +
                         " line declares it)");
  }
  ids_.emplace(id, IdUse{as_pose, false, line});
  if (as_pose) {
    PoseVertex pose;
    pose.id = id;
    graph_.poses.push_back(pose);
  } else {
    LandmarkVertex landmark;
    landmark.id = id;
    landmark.kind = LandmarkKind::kPoint;
    graph_.landmarks.push_back(landmark);
  }
  return Status::Ok();
}

Status G2oParser::Finish(int last_line) {
  if (graph_.poses.empty() && graph_.landmarks.empty() &&
      graph_.edges.empty()) {
    return Status::Error(Where(source_, std::max(1, last_line)) +
                         ": no vertex and no edge: expected VERTEX_SE2, "
                         "VERTEX2, VERTEX_XY, EDGE_SE2, EDGE2, EDGE_SE2_XY or "
                         "EDGE_SE2_PRIOR lines (empty file?)");
  }
  for (const Edge& edge : graph_.edges) {
    Status s = Resolve(edge.pose, /*as_pose=*/true, edge.source_line);
    if (s.ok() && edge.kind == EdgeKind::kRelativePose) {
      s = Resolve(edge.other, /*as_pose=*/true, edge.source_line);
    } else if (s.ok() && edge.kind == EdgeKind::kPoint) {
      s = Resolve(edge.other, /*as_pose=*/false, edge.source_line);
    }
    if (!s.ok()) return s;
  }
  for (const auto& [id, line] : fixes_) {
    const auto it = ids_.find(id);
    if (it == ids_.end() || !it->second.is_pose) {
      return Status::Error(Where(source_, line) + ": FIX of unknown pose id " +
                           std::to_string(id));
    }
    if (std::find(graph_.fixed_poses.begin(), graph_.fixed_poses.end(), id) ==
        graph_.fixed_poses.end()) {
      graph_.fixed_poses.push_back(id);
    }
  }
  return Status::Ok();
}

}  // namespace

Status ParseG2o(std::istream& in, const std::string& source_name, Graph* graph,
                G2oReadSummary* summary) {
  CHECK(graph != nullptr);
  G2oParser parser(source_name);
  internal::LineReader reader(in);
  while (reader.Next()) {
    const Status s = parser.ParseLine(reader.tokens(), reader.line_number());
    if (!s.ok()) return s;
  }
  if (reader.read_error()) {
    return Status::Error(Where(source_name, reader.line_number()) +
                         ": read error");
  }
  const Status s = parser.Finish(reader.line_number());
  if (!s.ok()) return s;
  std::swap(*graph, *parser.graph());
  if (summary != nullptr) *summary = parser.summary();
  return Status::Ok();
}

Status ReadG2o(const std::string& path, Graph* graph, G2oReadSummary* summary) {
  std::ifstream in;
  const Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  return ParseG2o(in, path, graph, summary);
}

}  // namespace splam
