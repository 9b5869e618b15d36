#include "datasets/victoria_park_reader.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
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

template <int N>
Status InformationFromCovariance(const Eigen::Matrix<double, N, N>& covariance,
                                 Eigen::Matrix<double, N, N>* information) {
  Status s = ValidateSpd<N>(covariance, "covariance");
  if (!s.ok()) return s;
  const Eigen::Matrix<double, N, N> inverse =
      covariance.llt().solve(Eigen::Matrix<double, N, N>::Identity());
  *information = 0.5 * (inverse + inverse.transpose());
  return ValidateSpd<N>(*information, "information (inverse covariance)");
}

struct IdUse {
  bool is_pose = true;
  int line = 0;
};

class VictoriaParkParser {
 public:
  explicit VictoriaParkParser(const std::string& source) : source_(source) {
    graph_.source = source;
  }

  Status ParseLine(const std::vector<std::string_view>& tokens, int line);
  Graph* graph() { return &graph_; }

 private:
  Status Use(int64_t id, bool as_pose, int line);

  std::string source_;
  Graph graph_;
  std::unordered_map<int64_t, IdUse> ids_;
};

Status VictoriaParkParser::Use(int64_t id, bool as_pose, int line) {
  const auto it = ids_.find(id);
  if (it != ids_.end()) {
    if (it->second.is_pose == as_pose) return Status::Ok();
    return Status::Error(Where(source_, line) + ": id " + std::to_string(id) +
                         " is used as a " + (as_pose ? "pose" : "landmark") +
                         " here but as a " +
                         (it->second.is_pose ? "pose" : "landmark") +
                         " at line " + std::to_string(it->second.line) +
                         " (poses and landmarks share one id space)");
  }
  ids_.emplace(id, IdUse{as_pose, line});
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

Status VictoriaParkParser::ParseLine(
    const std::vector<std::string_view>& tokens, int line) {
  const std::string where = Where(source_, line);
  const std::string_view tag = tokens[0];
  int64_t ids[2];
  double v[9];
  if (tag == "ODOMETRY") {
    Status s = ParseFields(where, tokens,
                           {"i", "j", "dx", "dy", "dth", "c_xx", "c_xy",
                            "c_xth", "c_yy", "c_yth", "c_thth"},
                           2, ids, v);
    if (!s.ok()) return s;
    if (ids[0] == ids[1]) {
      return Status::Error(where + ": self-edge: ODOMETRY from pose " +
                           std::to_string(ids[0]) + " to itself");
    }
    Eigen::Matrix3d covariance;
    covariance << v[3], v[4], v[5], v[4], v[6], v[7], v[5], v[7], v[8];
    Edge edge;
    edge.kind = EdgeKind::kRelativePose;
    edge.pose = ids[0];
    edge.other = ids[1];
    edge.measurement = Eigen::Vector3d(v[0], v[1], v[2]);
    edge.source_line = line;
    s = InformationFromCovariance<3>(covariance, &edge.information);
    if (!s.ok()) return Status::Error(where + ": ODOMETRY " + s.message());
    s = Use(ids[0], /*as_pose=*/true, line);
    if (s.ok()) s = Use(ids[1], /*as_pose=*/true, line);
    if (!s.ok()) return s;
    graph_.edges.push_back(edge);
    return Status::Ok();
  }
  if (tag == "LANDMARK") {
    Status s = ParseFields(
        where, tokens, {"i", "j", "x", "y", "c_xx", "c_xy", "c_yy"}, 2, ids, v);
    if (!s.ok()) return s;
    Eigen::Matrix2d covariance;
    covariance << v[2], v[3], v[3], v[4];
    Eigen::Matrix2d information;
    s = InformationFromCovariance<2>(covariance, &information);
    if (!s.ok()) return Status::Error(where + ": LANDMARK " + s.message());
    s = Use(ids[0], /*as_pose=*/true, line);
    if (s.ok()) s = Use(ids[1], /*as_pose=*/false, line);
    if (!s.ok()) return s;
    Edge edge;
    edge.kind = EdgeKind::kPoint;
    edge.pose = ids[0];
    edge.other = ids[1];
    edge.measurement = Eigen::Vector3d(v[0], v[1], 0.0);
    edge.information.topLeftCorner<2, 2>() = information;
    edge.source_line = line;
    graph_.edges.push_back(edge);
    return Status::Ok();
  }
  return Status::Error(where + ": unknown tag " + internal::Quote(tag) +
                       " (expected ODOMETRY or LANDMARK)");
}

}  // namespace

Status ParseVictoriaPark(std::istream& in, const std::string& source_name,
                         Graph* graph) {
  CHECK(graph != nullptr);
  VictoriaParkParser parser(source_name);
  internal::LineReader reader(in);
  while (reader.Next()) {
    const Status s = parser.ParseLine(reader.tokens(), reader.line_number());
    if (!s.ok()) return s;
  }
  if (reader.read_error()) {
    return Status::Error(Where(source_name, reader.line_number()) +
                         ": read error");
  }
  if (parser.graph()->edges.empty()) {
    return Status::Error(Where(source_name, std::max(1, reader.line_number())) +
                         ": no ODOMETRY or LANDMARK line (empty file?)");
  }
  std::swap(*graph, *parser.graph());
  return Status::Ok();
}

Status ReadVictoriaPark(const std::string& path, Graph* graph) {
  std::ifstream in;
  const Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  return ParseVictoriaPark(in, path, graph);
}

}  // namespace splam
