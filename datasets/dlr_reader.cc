#include "datasets/dlr_reader.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <set>

#include "datasets/internal/text_parser.h"
#include "factors/motion_model.h"
#include "factors/noise.h"

namespace splam {
namespace {

using internal::Quote;
using internal::Where;

Status Number(const std::string& where, std::string_view token,
              const char* name, double* value) {
  std::string_view t = token;
  if (!t.empty() && t.back() == '\r') t.remove_suffix(1);
  const char* begin = t.data();
  if (!t.empty() && t[0] == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, t.data() + t.size(), *value);
  if (ec != std::errc() || ptr != t.data() + t.size()) {
    return Status::Error(where + ": " + name +
                         " is not a number: " + Quote(token));
  }
  if (!std::isfinite(*value)) {
    return Status::Error(where + ": " + name + " is not finite");
  }
  return Status::Ok();
}

}  // namespace

bool LooksLikeDlrSpatialCognition(const std::string& path) {
  std::ifstream in(path);
  if (!in) return false;
  internal::LineReader reader(in);
  while (reader.Next()) {
    std::string_view t = reader.tokens()[0];
    if (!t.empty() && t.back() == '\r') t.remove_suffix(1);
    if (t.empty()) continue;
    return t == "STEP";
  }
  return false;
}

Status ReadDlrSpatialCognition(const std::string& path, Graph* graph,
                               DlrReadReport* report) {
  std::ifstream in;
  Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  return ParseDlrSpatialCognition(in, path, graph, report);
}

Status ParseDlrSpatialCognition(std::istream& in, const std::string& source,
                                Graph* graph, DlrReadReport* report) {
  Graph out;
  out.source = source;
  DlrReadReport rep;
  Status s;
  PoseVertex first;
  first.id = 0;
  first.has_initial = true;
  out.poses.push_back(first);
  std::set<LandmarkId> seen;
  Eigen::Matrix2d M;
  M << 0, -1, -1, 0;  // DLR (X right, -Y forward) -> splam (x fwd, y left)
  Eigen::Matrix3d J = Eigen::Matrix3d::Zero();
  J.topLeftCorner<2, 2>() = M;
  J(2, 2) = -1;
  internal::LineReader reader(in);
  while (reader.Next()) {
    std::vector<std::string_view> tokens = reader.tokens();
    // A lone "\r" token is the end of a CRLF line.
    if (!tokens.empty() && tokens.back() == "\r") tokens.pop_back();
    if (tokens.empty()) continue;
    std::string_view tag = tokens[0];
    if (!tag.empty() && tag.back() == '\r') tag.remove_suffix(1);
    const std::string where = Where(source, reader.line_number());
    if (tag == "STEP") {
      if (tokens.size() != 11) {
        return Status::Error(where +
                             ": STEP needs an image name and 9 numbers, got " +
                             std::to_string(tokens.size() - 1) + " fields");
      }
      const char* names[] = {"dX",  "dY",    "dPhi",  "cXX",    "cXY",
                             "cYY", "cXPhi", "cYPhi", "cPhiPhi"};
      double v[9];
      for (int i = 0; i < 9; ++i) {
        s = Number(where, tokens[2 + i], names[i], &v[i]);
        if (!s.ok()) return s;
      }
      Eigen::Matrix3d c;
      c << v[3], v[4], v[6], v[4], v[5], v[7], v[6], v[7], v[8];
      s = ValidateSpd<3>(c, "STEP covariance");
      if (!s.ok()) return Status::Error(where + ": " + s.message());
      RelativePoseWithCovariance odo;
      odo.T_a_b = J * Eigen::Vector3d(v[0], v[1], v[2]);
      odo.covariance = J * c * J.transpose();
      PoseVertex p;
      p.id = static_cast<PoseId>(out.poses.size());
      Edge e;
      e.kind = EdgeKind::kRelativePose;
      e.pose = p.id - 1;
      e.other = p.id;
      e.measurement = odo.T_a_b;
      e.information = RelativePoseFactorInformation(odo);
      e.source_line = reader.line_number();
      out.poses.push_back(p);
      out.edges.push_back(e);
      ++rep.steps;
    } else if (tag == "LANDMARK_C" || tag == "LANDMARK") {
      if (tokens.size() < 8) {
        return Status::Error(where + ": " + std::string(tag) +
                             " needs pX pY quality cXX cXY cYY ID, got " +
                             std::to_string(tokens.size() - 1) + " fields");
      }
      const char* names[] = {"pX", "pY", "quality", "cXX", "cXY", "cYY"};
      double v[6];
      for (int i = 0; i < 6; ++i) {
        s = Number(where, tokens[1 + i], names[i], &v[i]);
        if (!s.ok()) return s;
      }
      std::vector<long long> ids;
      for (size_t i = 7; i < tokens.size(); ++i) {
        double id = 0;
        s = Number(where, tokens[i], "ID", &id);
        if (!s.ok()) return s;
        if (id != std::floor(id) || id < -1) {
          return Status::Error(where + ": ID must be an integer >= -1");
        }
        ids.push_back(static_cast<long long>(id));
      }
      Eigen::Matrix2d c;
      c << v[3], v[4], v[4], v[5];
      s = ValidateSpd<2>(c, "LANDMARK covariance");
      if (!s.ok()) return Status::Error(where + ": " + s.message());
      if (ids.size() > 1) ++rep.multiple_ids;
      if (ids[0] < 0) {
        ++rep.unassociated_dropped;
        continue;
      }
      const LandmarkId lid = ids[0];
      if (seen.insert(lid).second) {
        LandmarkVertex l;
        l.id = lid;
        out.landmarks.push_back(l);
      }
      Edge e;
      e.kind = EdgeKind::kPoint;
      e.pose = out.poses.back().id;
      e.other = lid;
      e.measurement.head<2>() = M * Eigen::Vector2d(v[0], v[1]);
      const Eigen::Matrix2d cs = M * c * M.transpose();
      e.information.setZero();
      e.information.topLeftCorner<2, 2>() = cs.inverse();
      e.information = 0.5 * (e.information + e.information.transpose()).eval();
      e.source_line = reader.line_number();
      out.edges.push_back(e);
      ++rep.observations;
    } else {
      return Status::Error(where + ": unknown tag " + Quote(tag) +
                           " (expected STEP or LANDMARK_C)");
    }
  }
  if (reader.read_error()) return Status::Error(source + ": read error");
  if (rep.steps == 0) return Status::Error(source + ": no STEP record");
  *graph = std::move(out);
  if (report != nullptr) *report = rep;
  return Status::Ok();
}

}  // namespace splam
