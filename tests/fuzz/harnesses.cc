#include "tests/fuzz/harnesses.h"

#include <glog/logging.h>
#include <unistd.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "datasets/format.h"
#include "datasets/g2o_reader.h"
#include "datasets/g2o_writer.h"
#include "datasets/initial_guess.h"
#include "datasets/laser_log_reader.h"
#include "datasets/victoria_park_reader.h"
#include "datasets/world.h"
#include "factors/angle.h"
#include "factors/graph.h"
#include "factors/se2.h"
#include "factors/status.h"
#include "frontend/line_extraction.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace fuzz {
namespace {

bool known_issue_checks = true;

// Lines as std::getline counts them (what the readers number).
int CountLines(std::string_view input) {
  int lines = static_cast<int>(std::count(input.begin(), input.end(), '\n'));
  if (!input.empty() && input.back() != '\n') ++lines;
  return lines;
}

// "" if `s` is an error "<source>:<line>: ..." with a line in the input.
std::string CheckErrorMessage(const Status& s, const std::string& source,
                              int lines) {
  if (s.ok()) return "expected an error status";
  const std::string& m = s.message();
  if (m.find('\n') != std::string::npos || m.find('\r') != std::string::npos) {
    return "error message is not one line: " + m;
  }
  const std::string prefix = source + ":";
  if (m.compare(0, prefix.size(), prefix) != 0) {
    return "error message does not start with '" + prefix + "': " + m;
  }
  size_t i = prefix.size();
  int64_t line = 0;
  while (i < m.size() && m[i] >= '0' && m[i] <= '9' && line < 1000000000) {
    line = line * 10 + (m[i] - '0');
    ++i;
  }
  if (i == prefix.size() || i >= m.size() || m[i] != ':') {
    return "error message has no '<source>:<line>:' prefix: " + m;
  }
  if (line < 1 || line > std::max(1, lines)) {
    return "error message names line " + std::to_string(line) +
           " outside the input's " + std::to_string(lines) + " lines: " + m;
  }
  if (m.size() <= i + 2) return "error message says nothing: " + m;
  return "";
}

Graph Sentinel() {
  Graph g;
  g.source = "sentinel";
  PoseVertex p;
  p.id = 424242;
  g.poses.push_back(p);
  return g;
}

template <typename A, typename B>
bool SameMatrix(const A& a, const B& b) {
  // Exact, but -0 == 0; no NaN can reach here (checked separately).
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.array() == b.array()).all();
}

// "" when the graphs are equal. `compare_lines` and `compare_source` switch
// off what a round trip through a writer legitimately changes.
std::string DiffGraphs(const Graph& a, const Graph& b, bool compare_source,
                       bool compare_lines) {
  if (compare_source && a.source != b.source) {
    return "source differs: '" + a.source + "' vs '" + b.source + "'";
  }
  if (a.poses.size() != b.poses.size()) return "pose count differs";
  for (size_t i = 0; i < a.poses.size(); ++i) {
    const PoseVertex& p = a.poses[i];
    const PoseVertex& q = b.poses[i];
    if (p.id != q.id || p.has_initial != q.has_initial ||
        (p.has_initial && !SameMatrix(p.initial, q.initial))) {
      return "pose #" + std::to_string(i) + " differs";
    }
  }
  if (a.landmarks.size() != b.landmarks.size()) return "landmark count differs";
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const LandmarkVertex& p = a.landmarks[i];
    const LandmarkVertex& q = b.landmarks[i];
    if (p.id != q.id || p.kind != q.kind || p.has_initial != q.has_initial ||
        (p.has_initial && !SameMatrix(p.initial, q.initial))) {
      return "landmark #" + std::to_string(i) + " differs";
    }
  }
  if (a.edges.size() != b.edges.size()) return "edge count differs";
  for (size_t i = 0; i < a.edges.size(); ++i) {
    const Edge& e = a.edges[i];
    const Edge& f = b.edges[i];
    const int n = MeasurementDim(e.kind);
    if (e.kind != f.kind || e.pose != f.pose ||
        (e.kind != EdgeKind::kPosePrior && e.other != f.other) ||
        !SameMatrix(e.measurement.head(n), f.measurement.head(n)) ||
        !SameMatrix(e.information.topLeftCorner(n, n),
                    f.information.topLeftCorner(n, n)) ||
        (compare_lines && e.source_line != f.source_line)) {
      return "edge #" + std::to_string(i) + " differs (line " +
             std::to_string(e.source_line) + " vs " +
             std::to_string(f.source_line) + ")";
    }
  }
  if (a.fixed_poses != b.fixed_poses) return "fixed poses differ";
  return "";
}

// Well-formedness of a Graph that a reader accepted.
std::string CheckGraph(const Graph& g, const std::string& source, int lines,
                       bool victoria_park) {
  if (g.source != source) return "Graph::source is '" + g.source + "'";
  if (g.poses.empty() && g.landmarks.empty() && g.edges.empty()) {
    return "accepted an input without any vertex or edge";
  }
  if (victoria_park && g.edges.empty()) {
    return "accepted a Victoria Park input without any record";
  }
  std::unordered_set<int64_t> pose_ids;
  std::unordered_set<int64_t> landmark_ids;
  for (const PoseVertex& p : g.poses) {
    if (!pose_ids.insert(p.id).second) {
      return "duplicate pose id " + std::to_string(p.id);
    }
    if (p.has_initial && !p.initial.allFinite()) {
      return "pose " + std::to_string(p.id) + " has a non-finite value";
    }
    if (victoria_park && p.has_initial) {
      return "Victoria Park pose " + std::to_string(p.id) + " has a value";
    }
  }
  for (const LandmarkVertex& l : g.landmarks) {
    if (!landmark_ids.insert(l.id).second) {
      return "duplicate landmark id " + std::to_string(l.id);
    }
    if (pose_ids.count(l.id) != 0) {
      return "id " + std::to_string(l.id) + " is a pose and a landmark";
    }
    if (l.kind != LandmarkKind::kPoint) return "reader made a line landmark";
    if (l.has_initial && !l.initial.allFinite()) {
      return "landmark " + std::to_string(l.id) + " has a non-finite value";
    }
    if (victoria_park && l.has_initial) {
      return "Victoria Park landmark " + std::to_string(l.id) + " has a value";
    }
  }
  for (size_t i = 0; i < g.edges.size(); ++i) {
    const Edge& e = g.edges[i];
    const std::string what = "edge #" + std::to_string(i) + " (line " +
                             std::to_string(e.source_line) + ")";
    if (e.source_line < 1 || e.source_line > lines) {
      return what + ": source line outside the input's " +
             std::to_string(lines) + " lines";
    }
    if (i > 0 && e.source_line <= g.edges[i - 1].source_line) {
      return what + ": edges are not in file order";
    }
    if (pose_ids.count(e.pose) == 0) return what + ": names an unknown pose";
    switch (e.kind) {
      case EdgeKind::kRelativePose:
        if (pose_ids.count(e.other) == 0) {
          return what + ": names an unknown pose";
        }
        if (e.other == e.pose) return what + ": self-edge";
        break;
      case EdgeKind::kPoint:
        if (landmark_ids.count(e.other) == 0) {
          return what + ": names an unknown landmark";
        }
        break;
      case EdgeKind::kPosePrior:
        if (victoria_park) return what + ": Victoria Park has no priors";
        break;
      default:
        return what + ": a kind no reader makes";
    }
    const int n = MeasurementDim(e.kind);
    if (!e.measurement.head(n).allFinite()) {
      return what + ": non-finite measurement";
    }
    const Eigen::MatrixXd info = e.information.topLeftCorner(n, n);
    if (!info.allFinite()) return what + ": non-finite information";
    if (!SameMatrix(info, Eigen::MatrixXd(info.transpose()))) {
      return what + ": information is not symmetric";
    }
    Eigen::LLT<Eigen::MatrixXd> llt(info);
    if (llt.info() != Eigen::Success) {
      return what + ": information is not positive definite";
    }
    if (known_issue_checks && !Eigen::MatrixXd(llt.matrixL()).allFinite()) {
      return what +
             ": information has a NaN Cholesky factor (not positive "
             "definite)";
    }
  }
  std::set<PoseId> fixed;
  for (PoseId id : g.fixed_poses) {
    if (pose_ids.count(id) == 0) {
      return "FIX of unknown pose " + std::to_string(id);
    }
    if (!fixed.insert(id).second) return "FIX pose listed twice";
  }
  if (victoria_park && !g.fixed_poses.empty()) return "Victoria Park FIX";
  return "";
}

enum class Reader { kG2o, kVictoriaPark };

Status Parse(Reader reader, std::string_view input, const std::string& source,
             Graph* graph) {
  std::istringstream in{std::string(input)};
  return reader == Reader::kG2o ? ParseG2o(in, source, graph)
                                : ParseVictoriaPark(in, source, graph);
}

// One reader, the invariants of the header comment.
std::string CheckReader(Reader reader, std::string_view input) {
  const int lines = CountLines(input);
  Graph graph = Sentinel();
  const Status s = Parse(reader, input, kSourceName, &graph);
  if (!s.ok()) {
    std::string failure = CheckErrorMessage(s, kSourceName, lines);
    if (failure.empty()) {
      failure = DiffGraphs(graph, Sentinel(), true, true);
      if (!failure.empty())
        failure = "a rejected input changed the graph: " + failure;
    }
    return failure;
  }
  return CheckGraph(graph, kSourceName, lines, reader == Reader::kVictoriaPark);
}

// The g2o writer must give back exactly what the reader read.
std::string CheckG2oRoundTrip(const Graph& graph) {
  Estimate estimate;
  Graph expected = graph;
  expected.source = "round-trip";
  for (PoseVertex& p : expected.poses) {
    if (!p.has_initial) p.initial = Eigen::Vector3d::Zero();
    p.has_initial = true;
    estimate.poses[p.id] = p.initial;
  }
  for (LandmarkVertex& l : expected.landmarks) {
    if (!l.has_initial) l.initial = Eigen::Vector2d::Zero();
    l.has_initial = true;
    estimate.landmarks[l.id] = l.initial;
  }
  std::ostringstream out;
  const Status w = WriteG2o(out, "round-trip", graph, estimate);
  if (!w.ok())
    return "WriteG2o rejected a graph the reader accepted: " + w.message();
  std::istringstream in(out.str());
  Graph reread;
  const Status r = ParseG2o(in, "round-trip", &reread);
  if (!r.ok()) return "ParseG2o rejected WriteG2o's output: " + r.message();
  const std::string diff = DiffGraphs(expected, reread, true, false);
  if (!diff.empty()) return "g2o round trip changed the graph: " + diff;
  return "";
}

}  // namespace

std::string CheckG2o(std::string_view input) {
  std::string failure = CheckReader(Reader::kG2o, input);
  if (!failure.empty()) return failure;
  Graph graph;
  if (Parse(Reader::kG2o, input, kSourceName, &graph).ok()) {
    failure = CheckG2oRoundTrip(graph);
  }
  return failure;
}

std::string CheckVictoriaPark(std::string_view input) {
  return CheckReader(Reader::kVictoriaPark, input);
}

std::string CheckFormat(std::string_view input,
                        const std::string& scratch_path) {
  {
    std::ofstream out(scratch_path, std::ios::binary | std::ios::trunc);
    out.write(input.data(), static_cast<std::streamsize>(input.size()));
    out.close();
    if (!out) return "cannot write the scratch file " + scratch_path;
  }
  const int lines = CountLines(input);
  // ReadDataset sets the format only once detection succeeded.
  constexpr auto kUnset = static_cast<DatasetFormat>(-1);
  DatasetFormat detected = kUnset;
  Graph via_file = Sentinel();
  const Status r = ReadDataset(scratch_path, &detected, &via_file);
  if (detected == kUnset) {
    if (r.ok()) return "ReadDataset succeeded without detecting a format";
    std::string failure = CheckErrorMessage(r, scratch_path, lines);
    if (!failure.empty()) return "format detection: " + failure;
    failure = DiffGraphs(via_file, Sentinel(), true, true);
    if (!failure.empty())
      return "a rejected file changed the graph: " + failure;
    return "";
  }
  if (detected != DatasetFormat::kG2o &&
      detected != DatasetFormat::kVictoriaPark) {
    return "ReadDataset reported an unknown format";
  }
  const Reader reader =
      detected == DatasetFormat::kG2o ? Reader::kG2o : Reader::kVictoriaPark;
  Graph via_stream = Sentinel();
  const Status p = Parse(reader, input, scratch_path, &via_stream);
  if (p.ok() != r.ok() || p.message() != r.message()) {
    return "ReadDataset and the stream parser disagree: '" + r.message() +
           "' vs '" + p.message() + "'";
  }
  std::string failure = DiffGraphs(via_file, via_stream, true, true);
  if (!failure.empty())
    return "ReadDataset and the stream parser differ: " + failure;
  failure = r.ok() ? CheckGraph(via_file, scratch_path, lines,
                                reader == Reader::kVictoriaPark)
                   : CheckErrorMessage(r, scratch_path, lines);
  if (!failure.empty()) return "ReadDataset: " + failure;
  // The first tag belongs to one format only: the other reader must refuse.
  Graph other;
  const Status o =
      Parse(reader == Reader::kG2o ? Reader::kVictoriaPark : Reader::kG2o,
            input, scratch_path, &other);
  if (o.ok()) return "both readers accepted the same input";
  return "";
}

void SetKnownIssueChecks(bool enabled) { known_issue_checks = enabled; }

void SetKnownIssueChecksFromEnvironment() {
  const char* value = std::getenv("SPLAM_FUZZ_KNOWN_ISSUES");
  SetKnownIssueChecks(value == nullptr || std::string(value) != "0");
}

namespace {

// Parses `input` as g2o, else as Victoria Park, and completes the initial
// guess. Returns false with `failure` set to "" (input rejected as it should
// be) or to a broken invariant.
bool ParseAndGuess(std::string_view input, Graph* out, std::string* failure) {
  *failure = "";
  const int lines = CountLines(input);
  Graph graph;
  Status s = Parse(Reader::kG2o, input, kSourceName, &graph);
  if (!s.ok()) {
    // Victoria Park inputs reach the solver too (point landmarks).
    Graph vp;
    const Status v = Parse(Reader::kVictoriaPark, input, kSourceName, &vp);
    if (!v.ok()) {
      *failure = CheckErrorMessage(s, kSourceName, lines);
      return false;
    }
    graph = std::move(vp);
  }
  const Graph parsed = graph;
  InitialGuessReport report;
  s = CompleteInitialGuess(&graph, &report);
  if (!s.ok()) {
    if (s.message().compare(0, std::string(kSourceName).size(), kSourceName) !=
        0) {
      *failure =
          "CompleteInitialGuess error does not name the source: " + s.message();
    } else if (!DiffGraphs(graph, parsed, true, true).empty()) {
      *failure = "CompleteInitialGuess failed but changed the graph: " +
                 DiffGraphs(graph, parsed, true, true);
    }
    return false;
  }
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    const PoseVertex& p = graph.poses[i];
    if (!p.has_initial) {
      *failure = "CompleteInitialGuess left a pose without value";
    } else if (parsed.poses[i].has_initial &&
               !SameMatrix(p.initial, parsed.poses[i].initial)) {
      *failure = "CompleteInitialGuess changed a given initial value";
    }
  }
  for (const LandmarkVertex& l : graph.landmarks) {
    if (!l.has_initial)
      *failure = "CompleteInitialGuess left a landmark without value";
  }
  if (!graph.poses.empty() && report.components < 1) {
    *failure = "CompleteInitialGuess reports no component";
  }
  if (!failure->empty()) return false;
  *out = std::move(graph);
  return true;
}

bool InitialGuessIsFinite(const Graph& graph) {
  for (const PoseVertex& p : graph.poses) {
    if (!p.initial.allFinite()) return false;
  }
  for (const LandmarkVertex& l : graph.landmarks) {
    if (!l.initial.allFinite()) return false;
  }
  return true;
}

// Every vertex of `graph` has a finite estimate in `smoother`. With
// `skip_unobserved` and the known-issue checks off, landmarks that no edge
// observes are not required (RunIncremental once dropped them).
std::string CheckEstimate(const Graph& graph, const Smoother& smoother,
                          const char* solver, bool skip_unobserved = false) {
  std::unordered_set<LandmarkId> observed;
  for (const Edge& e : graph.edges) {
    if (IsLandmarkEdge(e.kind)) observed.insert(e.other);
  }
  for (const PoseVertex& p : graph.poses) {
    if (!smoother.HasPose(p.id)) {
      return std::string(solver) + " lost pose " + std::to_string(p.id);
    }
    if (!smoother.Pose(p.id).allFinite()) {
      return std::string(solver) + " succeeded with a non-finite pose " +
             std::to_string(p.id);
    }
  }
  for (const LandmarkVertex& l : graph.landmarks) {
    if (skip_unobserved && !known_issue_checks && observed.count(l.id) == 0) {
      continue;
    }
    if (!smoother.HasLandmark(l.id)) {
      return std::string(solver) + " lost landmark " + std::to_string(l.id);
    }
    if (!smoother.Landmark(l.id).allFinite()) {
      return std::string(solver) + " succeeded with a non-finite landmark " +
             std::to_string(l.id);
    }
  }
  return "";
}

}  // namespace

std::string CheckEndToEnd(std::string_view input) {
  if (input.size() > kEndToEndMaxBytes) return "";
  Graph graph;
  std::string failure;
  if (!ParseAndGuess(input, &graph, &failure)) return failure;
  const bool finite = InitialGuessIsFinite(graph);

  RunOptions options;
  options.smoother.max_iterations = kEndToEndMaxIterations;
  Smoother smoother(options.smoother);
  RunSummary summary;
  const Status s = RunBatch(graph, options, &smoother, &summary);
  if (!s.ok()) {
    if (s.message().empty()) return "RunBatch failed with an empty message";
    return "";
  }
  if (!finite) return "RunBatch accepted a non-finite initial guess";
  failure = CheckEstimate(graph, smoother, "RunBatch");
  if (!failure.empty()) return failure;
  const Estimate estimate = smoother.GetEstimate();
  std::ostringstream costs;
  costs.precision(17);
  costs << " (cost " << summary.initial_cost << " -> " << summary.final_cost
        << ", " << summary.iterations << " iterations: " << summary.message
        << ")";
  if (std::isnan(summary.final_cost) || summary.final_cost < 0.0) {
    return "RunBatch succeeded with a NaN or negative cost" + costs.str();
  }
  if (known_issue_checks && !std::isfinite(summary.final_cost)) {
    return "RunBatch succeeded with an infinite cost" + costs.str();
  }
  // Levenberg-Marquardt only accepts descending steps (monotonic mode).
  if (summary.final_cost > summary.initial_cost * (1.0 + 1e-9) + 1e-12) {
    return "RunBatch raised the cost" + costs.str();
  }
  if (known_issue_checks) {
    std::unordered_map<PoseId, Eigen::Vector3d> initial;
    for (const PoseVertex& p : graph.poses) initial[p.id] = p.initial;
    for (PoseId id : graph.fixed_poses) {
      Eigen::Vector3d expected = initial[id];
      expected(2) = WrapAngle(expected(2));
      if (!SameMatrix(estimate.poses.at(id), expected)) {
        return "FIX pose " + std::to_string(id) + " moved";
      }
    }
  }
  return "";
}

void QuietLogging() {
  FLAGS_minloglevel = google::GLOG_ERROR;
  FLAGS_logtostderr = true;
}

ScratchFile::ScratchFile(const std::string& tag) {
  std::error_code ec;
  std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  if (ec) dir = "/tmp";
  path_ =
      (dir / ("splam-fuzz-" + tag + "-" + std::to_string(getpid()))).string();
}

ScratchFile::~ScratchFile() {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

namespace {

// Connected components of poses joined by relative-pose edges and shared
// landmarks (the solver's notion: one gauge each).
int CountComponents(const Graph& graph) {
  std::unordered_map<PoseId, int> index;
  for (const PoseVertex& p : graph.poses) {
    index.emplace(p.id, static_cast<int>(index.size()));
  }
  std::vector<int> parent(index.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  std::unordered_map<LandmarkId, int> seen_from;
  for (const Edge& e : graph.edges) {
    const int a = index.at(e.pose);
    int b = a;
    if (e.kind == EdgeKind::kRelativePose) {
      b = index.at(e.other);
    } else if (IsLandmarkEdge(e.kind)) {
      b = seen_from.emplace(e.other, a).first->second;
    }
    parent[find(a)] = find(b);
  }
  int components = 0;
  for (size_t i = 0; i < parent.size(); ++i) {
    components += find(static_cast<int>(i)) == static_cast<int>(i);
  }
  return components;
}

}  // namespace

std::string CheckIncremental(std::string_view input) {
  if (input.size() > kEndToEndMaxBytes) return "";
  Graph graph;
  std::string failure;
  if (!ParseAndGuess(input, &graph, &failure)) return failure;
  const bool finite = InitialGuessIsFinite(graph);
  // With the known-issue checks off, skip what once hung: several components
  // made Update() grow a rejected window until its radius overflowed.
  if (!known_issue_checks && CountComponents(graph) > 1) return "";

  RunOptions options;
  options.smoother.max_iterations = kEndToEndMaxIterations;
  options.smoother.window_max_iterations = 3;
  options.smoother.window_poses = 2 + static_cast<int>(input.size() % 5);
  const MarginalizationPolicy policies[] = {
      MarginalizationPolicy::kNone, MarginalizationPolicy::kFixedLag,
      MarginalizationPolicy::kEveryK, MarginalizationPolicy::kOpportunistic};
  options.marginalization.policy = policies[(input.size() / 5) % 4];
  options.marginalization.lag = 1 + static_cast<int>((input.size() / 20) % 4);
  options.marginalization.every = 1 + static_cast<int>((input.size() / 80) % 4);
  options.final_full_solve = (input.size() / 320) % 2 == 0;
  Smoother smoother(options.smoother);
  RunSummary summary;
  const Status s = RunIncremental(graph, options, &smoother, &summary);
  if (!s.ok()) {
    if (s.message().empty())
      return "RunIncremental failed with an empty message";
    return "";
  }
  if (!finite) return "RunIncremental accepted a non-finite initial guess";
  failure = CheckEstimate(graph, smoother, "RunIncremental",
                          /*skip_unobserved=*/true);
  if (!failure.empty()) return failure;
  if (std::isnan(summary.final_cost) || summary.final_cost < 0.0) {
    return "RunIncremental succeeded with a NaN or negative cost";
  }
  return "";
}

// ---------------------------------------------------------------------------
// Laser logs, worlds and the line extractor (issue 5's readers and front-end).

namespace {

bool IsWrapped(double angle) { return angle > -kPi && angle <= kPi; }

bool check_wrapping = true;  // set per input by the laser log and world checks

LaserLog SentinelLog() {
  LaserLog log;
  log.source = "sentinel";
  log.format = "sentinel";
  LaserLogRecord r;
  r.source_line = 424242;
  r.time_s = 4.2;
  r.scan.ranges_m = {1.0, 2.0};
  r.scan.bearings_rad = {0.0, 0.1};
  log.records.push_back(r);
  return log;
}

// "" when the logs are equal.
std::string DiffLogs(const LaserLog& a, const LaserLog& b) {
  if (a.source != b.source) return "source differs";
  if (a.format != b.format) return "format differs";
  if (a.records.size() != b.records.size()) return "record count differs";
  for (size_t i = 0; i < a.records.size(); ++i) {
    const LaserLogRecord& p = a.records[i];
    const LaserLogRecord& q = b.records[i];
    if (p.source_line != q.source_line || p.time_s != q.time_s ||
        p.has_reference != q.has_reference ||
        !SameMatrix(p.odometry, q.odometry) ||
        !SameMatrix(p.reference, q.reference) ||
        p.scan.ranges_m != q.scan.ranges_m ||
        p.scan.bearings_rad != q.scan.bearings_rad ||
        p.scan.min_range_m != q.scan.min_range_m ||
        p.scan.max_range_m != q.scan.max_range_m ||
        !SameMatrix(p.scan.T_robot_sensor, q.scan.T_robot_sensor)) {
      return "record #" + std::to_string(i) + " differs";
    }
  }
  return "";
}

std::string CheckPose(const Eigen::Vector3d& pose, const std::string& what) {
  if (!pose.allFinite()) return what + " is not finite";
  if (check_wrapping && !IsWrapped(pose(2))) {
    return what + " angle is not in (-pi, pi]";
  }
  return "";
}

// Well-formedness of a log a reader accepted.
std::string CheckLog(const LaserLog& log, const std::string& source,
                     const std::string& format, int lines) {
  if (log.source != source) return "LaserLog::source is '" + log.source + "'";
  if (log.format != format) return "LaserLog::format is '" + log.format + "'";
  if (log.records.empty()) return "accepted a log without records";
  for (size_t i = 0; i < log.records.size(); ++i) {
    const LaserLogRecord& r = log.records[i];
    const std::string what = "record #" + std::to_string(i) + " (line " +
                             std::to_string(r.source_line) + ")";
    if (r.source_line < 1 || r.source_line > lines) {
      return what + ": source line outside the input's " +
             std::to_string(lines) + " lines";
    }
    if (i > 0 && r.source_line <= log.records[i - 1].source_line) {
      return what + ": records are not in file order";
    }
    std::string failure = CheckPose(r.odometry, what + ": odometry");
    if (!failure.empty()) return failure;
    if (r.has_reference != (format == "carmen")) {
      return what + ": has_reference is wrong for " + format;
    }
    failure = CheckPose(r.reference, what + ": reference");
    if (!failure.empty()) return failure;
    if (!std::isfinite(r.time_s)) return what + ": time is not finite";
    const LaserScan& scan = r.scan;
    if (scan.size() < 2) return what + ": scan has fewer than 2 beams";
    if (scan.bearings_rad.size() != scan.ranges_m.size()) {
      return what + ": bearings and ranges differ in number";
    }
    if (!(std::isfinite(scan.min_range_m) && std::isfinite(scan.max_range_m) &&
          scan.min_range_m >= 0.0 && scan.min_range_m < scan.max_range_m)) {
      std::ostringstream os;
      os.precision(17);
      os << what << ": range limits are not 0 <= min < max: ["
         << scan.min_range_m << ", " << scan.max_range_m << ")";
      return os.str();
    }
    if (!scan.T_robot_sensor.allFinite()) {
      return what + ": sensor pose is not finite";
    }
    for (int b = 0; b < scan.size(); ++b) {
      const double bearing = scan.bearings_rad[b];
      if (!std::isfinite(bearing) || bearing < -kPi || bearing > kPi) {
        return what + ": bearing " + std::to_string(b) + " not in [-pi, pi]";
      }
      if (b > 0 && !(bearing > scan.bearings_rad[b - 1])) {
        return what + ": bearings do not increase";
      }
      const double range = scan.ranges_m[b];
      if (!std::isfinite(range)) return what + ": non-finite range";
      if (range < 0.0) {
        return what + ": negative range";
      }
    }
  }
  return "";
}

enum class LogReader { kCarmen, kDuke, kMines, kAuto };

Status ParseLog(LogReader reader, const std::string& text, LaserLog* log) {
  switch (reader) {
    case LogReader::kCarmen:
      return ParseCarmenLog(text, kSourceName, log);
    case LogReader::kDuke:
      return ParseDukeLog(text, kSourceName, log);
    case LogReader::kMines:
      return ParseMinesLog(text, kSourceName, log);
    case LogReader::kAuto:
      break;
  }
  return ParseLaserLog(text, kSourceName, "auto", log);
}

}  // namespace

std::string CheckLaserLog(std::string_view input) {
  // Angles are always checked to be wrapped: WrapAngle(double) is exact for
  // any magnitude since bug 2 (WrapAngle(-1.157e17) was -16) was fixed.
  check_wrapping = true;
  const std::string text(input);
  const int lines = CountLines(input);
  const struct {
    LogReader reader;
    const char* format;
  } readers[] = {{LogReader::kCarmen, "carmen"},
                 {LogReader::kDuke, "duke"},
                 {LogReader::kMines, "mines"}};
  Status statuses[3];
  LaserLog logs[3];
  // Every reader's broken invariant, so that one reader's bug does not hide
  // another's.
  std::string failures;
  for (int k = 0; k < 3; ++k) {
    logs[k] = SentinelLog();
    statuses[k] = ParseLog(readers[k].reader, text, &logs[k]);
    const std::string name = std::string(readers[k].format) + " reader: ";
    std::string failure;
    if (!statuses[k].ok()) {
      failure = CheckErrorMessage(statuses[k], kSourceName, lines);
      if (failure.empty()) {
        failure = DiffLogs(logs[k], SentinelLog());
        if (!failure.empty())
          failure = "a rejected input changed the log: " + failure;
      }
    } else {
      failure = CheckLog(logs[k], kSourceName, readers[k].format, lines);
    }
    if (!failure.empty())
      failures += (failures.empty() ? "" : " | ") + name + failure;
  }
  if (!failures.empty()) return failures;
  // "auto" must give what the reader of the format it detects gives.
  LaserLog detected = SentinelLog();
  const Status a = ParseLog(LogReader::kAuto, text, &detected);
  if (a.ok()) {
    for (int k = 0; k < 3; ++k) {
      if (detected.format == readers[k].format) {
        if (!statuses[k].ok()) return "auto accepted what its reader rejects";
        const std::string diff = DiffLogs(detected, logs[k]);
        if (!diff.empty()) return "auto and its reader differ: " + diff;
        return "";
      }
    }
    return "auto reported format '" + detected.format + "'";
  }
  bool matches = false;
  for (int k = 0; k < 3; ++k) {
    matches =
        matches || (!statuses[k].ok() && statuses[k].message() == a.message());
  }
  if (!matches) {
    std::string failure = CheckErrorMessage(a, kSourceName, lines);
    if (!failure.empty()) return "auto: " + failure;
  }
  const std::string diff = DiffLogs(detected, SentinelLog());
  if (!diff.empty()) return "auto: a rejected input changed the log: " + diff;
  return "";
}

namespace {

World SentinelWorld() {
  World w;
  w.name = "sentinel";
  w.bounds_max = Eigen::Vector2d(4, 2);
  w.walls.push_back({Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0)});
  w.points[4242] = Eigen::Vector2d(1, 1);
  w.line_of_wall = {0};
  w.lines = {Eigen::Vector2d(-0.5 * kPi, 0.0)};
  return w;
}

std::string DiffWorlds(const World& a, const World& b) {
  auto same_points = [](const std::map<int64_t, Eigen::Vector2d>& x,
                        const std::map<int64_t, Eigen::Vector2d>& y) {
    if (x.size() != y.size()) return false;
    for (auto i = x.begin(), j = y.begin(); i != x.end(); ++i, ++j) {
      if (i->first != j->first || !SameMatrix(i->second, j->second)) {
        return false;
      }
    }
    return true;
  };
  auto same_vectors = [](const std::vector<Eigen::Vector2d>& x,
                         const std::vector<Eigen::Vector2d>& y) {
    if (x.size() != y.size()) return false;
    for (size_t i = 0; i < x.size(); ++i) {
      if (!SameMatrix(x[i], y[i])) return false;
    }
    return true;
  };
  if (a.name != b.name) return "name differs";
  if (!SameMatrix(a.bounds_min, b.bounds_min) ||
      !SameMatrix(a.bounds_max, b.bounds_max) ||
      !SameMatrix(a.start, b.start)) {
    return "bounds or start differ";
  }
  if (a.walls.size() != b.walls.size()) return "wall count differs";
  for (size_t i = 0; i < a.walls.size(); ++i) {
    if (!SameMatrix(a.walls[i].a, b.walls[i].a) ||
        !SameMatrix(a.walls[i].b, b.walls[i].b)) {
      return "wall #" + std::to_string(i) + " differs";
    }
  }
  if (!same_points(a.points, b.points)) return "points differ";
  if (!same_points(a.targets, b.targets)) return "targets differ";
  if (!same_vectors(a.waypoints, b.waypoints)) return "waypoints differ";
  if (a.line_of_wall != b.line_of_wall || !same_vectors(a.lines, b.lines)) {
    return "lines differ";
  }
  return "";
}

bool StrictlyInside(const World& w, const Eigen::Vector2d& p) {
  return (p.array() > w.bounds_min.array()).all() &&
         (p.array() < w.bounds_max.array()).all();
}

// Well-formedness of a world the reader accepted.
std::string CheckWorldData(const World& w, const std::string& source) {
  if (w.name != source) return "World::name is '" + w.name + "'";
  if (!w.bounds_min.allFinite() || !w.bounds_max.allFinite()) {
    return "bounds are not finite";
  }
  if (!(w.bounds_min.array() < w.bounds_max.array()).all()) {
    return "bounds do not have min < max";
  }
  std::string failure = CheckPose(w.start, "start");
  if (!failure.empty()) return failure;
  if (!StrictlyInside(w, w.start.head<2>())) return "start outside the bounds";
  if (w.walls.empty()) return "accepted a world without walls";
  if (w.line_of_wall.size() != w.walls.size()) {
    return "line_of_wall does not have one entry per wall";
  }
  for (const auto* m : {&w.points, &w.targets}) {
    for (const auto& [id, p] : *m) {
      if (!p.allFinite())
        return "point or target " + std::to_string(id) + " is not finite";
    }
  }
  for (const Eigen::Vector2d& p : w.waypoints) {
    if (!p.allFinite()) return "waypoint is not finite";
    if (!StrictlyInside(w, p)) return "waypoint outside the bounds";
  }
  for (const Eigen::Vector2d& l : w.lines) {
    if (!l.allFinite()) continue;  // checked per wall below
    if (!IsWrapped(l(0))) return "a wall line's alpha is not in (-pi, pi]";
    if (l(1) < 0.0) return "a wall line has d < 0";
  }
  for (size_t i = 0; i < w.walls.size(); ++i) {
    const WorldWall& wall = w.walls[i];
    const std::string what = "wall #" + std::to_string(i);
    if (!wall.a.allFinite() || !wall.b.allFinite()) {
      return what + " is not finite";
    }
    if (!((wall.b - wall.a).norm() > 0.0)) return what + " has zero length";
    const int index = w.line_of_wall[i];
    if (index < 0 || index >= static_cast<int>(w.lines.size())) {
      return what + " names line " + std::to_string(index) + " of " +
             std::to_string(w.lines.size());
    }
    const Eigen::Vector2d own = WallLine(wall);
    const Eigen::Vector2d& shared = w.lines[index];
    if (!own.allFinite() || !shared.allFinite()) {
      return what + ": its line is not finite";
    }
    // Both end points lie on the wall's own line (rounding: a few ulps of
    // the coordinates).
    const Eigen::Vector2d normal(std::cos(own(0)), std::sin(own(0)));
    const double scale = 1.0 + wall.a.norm() + wall.b.norm();
    if (std::abs(normal.dot(wall.a) - own(1)) > 1e-12 * scale ||
        std::abs(normal.dot(wall.b) - own(1)) > 1e-12 * scale) {
      return what + ": its end points are not on WallLine(wall)";
    }
    // The reader groups lines within 1e-6 in alpha and d (alpha and
    // alpha + pi when d ~ 0).
    const double dalpha = std::abs(WrapAngle(own(0) - shared(0)));
    const bool same = (dalpha < 1e-6 ||
                       (shared(1) < 1e-6 && std::abs(dalpha - kPi) < 1e-6)) &&
                      std::abs(own(1) - shared(1)) < 1e-6;
    if (!same) return what + " is not on its line";
  }
  return "";
}

}  // namespace

std::string CheckWorld(std::string_view input) {
  // Angles are always checked to be wrapped: WrapAngle(double) is exact for
  // any magnitude since bug 2 (WrapAngle(-1.157e17) was -16) was fixed.
  check_wrapping = true;
  const int lines = CountLines(input);
  World world = SentinelWorld();
  const Status s = ParseWorld(std::string(input), kSourceName, &world);
  if (!s.ok()) {
    std::string failure = CheckErrorMessage(s, kSourceName, lines);
    if (failure.empty()) {
      failure = DiffWorlds(world, SentinelWorld());
      if (!failure.empty())
        failure = "a rejected input changed the world: " + failure;
    }
    return failure;
  }
  return CheckWorldData(world, kSourceName);
}

namespace {

// The bytes of a line extraction input, read front to back; 0 past the end.
uint8_t ByteAt(std::string_view input, size_t i) {
  return i < input.size() ? static_cast<uint8_t>(input[i]) : 0;
}

constexpr size_t kLineExtractionHeaderBytes = 8;

// DecodeLineExtractionInput: a scan and extraction options. Header (8 bytes):
//   h0: sigma_range_m {1, 10, 20, 50} mm (bits 0-1), min_points
//       {2, 3, 4, 6, 8, 10, 12, 16} (2-4), min_length_m {0.5, 0} (5),
//       gauss_newton_iterations {0, 1, 3, 8} (6-7);
//   h1: max_range_m {1, 5.6, 8, 81} (0-1), min_range_m {0.02, 0} (2), sensor
//       pose {0, (0.145, 0, 0), (-0.3, 0.2, 2.5), (0, 0, pi)} (3-4), bearing
//       mode (5-7): 0-3 increasing, 4 decreasing, 5 pairs of equal bearings,
//       6 one NaN bearing, 7 one +inf bearing;
//   h2: first bearing -pi + h2 * 2 pi / 256;
//   h3: field of view (h3 + 1) * 2 pi / 128 (up to 4 pi: beams may wrap);
//   h4: range step {1, 5, 20, 100} mm (0-1), starting range
//       (h4 >> 2) / 63 * 1.05 * max_range (2-7);
//   h5: index (mod n) of the NaN or inf bearing;
//   h6: max_incidence_rad {1.2, 0.3, 1.5, 1.0} (0-1), split_distance_m
//       {0.1, 0.02, 0.3, 1.0} (2-3), gap_range_factor {4, 0, 1, 20} (4-5),
//       max_point_gap_m {0.3, 0.05, 1, 5} (6-7);
//   h7: max_rms_sigma {3, 1, 10, 0.5} (0-1), merge_chi2_probability
//       {0.999, 0.5, 0.9, 0.999999} (2-3).
// Then one byte per beam (at most kLineExtractionMaxBeams): 0xFF NaN, 0xFE
// +inf, 0xFD -inf, 0xFC exactly max_range, 0xFB minus the current range, 0xFA
// zero, 0xF9 exactly min_range, 0xF8 the largest double below max_range;
// any other byte b moves the current range by (b - 124) range steps (so
// smooth walls and corners are a few bytes away; it may go negative).
}  // namespace

void DecodeLineExtractionInput(std::string_view input, LaserScan* scan,
                               LineExtractionOptions* options) {
  const uint8_t h[kLineExtractionHeaderBytes] = {
      ByteAt(input, 0), ByteAt(input, 1), ByteAt(input, 2), ByteAt(input, 3),
      ByteAt(input, 4), ByteAt(input, 5), ByteAt(input, 6), ByteAt(input, 7)};
  static constexpr double kSigma[] = {0.001, 0.01, 0.02, 0.05};
  static constexpr int kMinPoints[] = {2, 3, 4, 6, 8, 10, 12, 16};
  static constexpr int kIterations[] = {0, 1, 3, 8};
  static constexpr double kMaxRange[] = {1.0, 5.6, 8.0, 81.0};
  static constexpr double kStep[] = {0.001, 0.005, 0.02, 0.1};
  static constexpr double kIncidence[] = {1.2, 0.3, 1.5, 1.0};
  static constexpr double kSplit[] = {0.1, 0.02, 0.3, 1.0};
  static constexpr double kGapFactor[] = {4.0, 0.0, 1.0, 20.0};
  static constexpr double kGap[] = {0.3, 0.05, 1.0, 5.0};
  static constexpr double kRms[] = {3.0, 1.0, 10.0, 0.5};
  static constexpr double kMerge[] = {0.999, 0.5, 0.9, 0.999999};
  options->sigma_range_m = kSigma[h[0] & 3];
  options->min_points = kMinPoints[(h[0] >> 2) & 7];
  options->min_length_m = (h[0] >> 5) & 1 ? 0.0 : 0.5;
  options->gauss_newton_iterations = kIterations[(h[0] >> 6) & 3];
  options->max_incidence_rad = kIncidence[h[6] & 3];
  options->split_distance_m = kSplit[(h[6] >> 2) & 3];
  options->gap_range_factor = kGapFactor[(h[6] >> 4) & 3];
  options->max_point_gap_m = kGap[(h[6] >> 6) & 3];
  options->max_rms_sigma = kRms[h[7] & 3];
  options->merge_chi2_probability = kMerge[(h[7] >> 2) & 3];

  scan->max_range_m = kMaxRange[h[1] & 3];
  scan->min_range_m = (h[1] >> 2) & 1 ? 0.0 : 0.02;
  const Eigen::Vector3d sensors[] = {
      Eigen::Vector3d::Zero(), Eigen::Vector3d(0.145, 0.0, 0.0),
      Eigen::Vector3d(-0.3, 0.2, 2.5), Eigen::Vector3d(0.0, 0.0, kPi)};
  scan->T_robot_sensor = sensors[(h[1] >> 3) & 3];
  const int mode = (h[1] >> 5) & 7;
  const double first = -kPi + h[2] * kTwoPi / 256.0;
  const double fov = (h[3] + 1) * kTwoPi / 128.0;
  const double range_step = kStep[h[4] & 3];
  double level = (h[4] >> 2) / 63.0 * 1.05 * scan->max_range_m;

  const size_t beams = input.size() > kLineExtractionHeaderBytes
                           ? input.size() - kLineExtractionHeaderBytes
                           : 0;
  const int n =
      static_cast<int>(std::min<size_t>(beams, kLineExtractionMaxBeams));
  scan->ranges_m.resize(n);
  scan->bearings_rad.resize(n);
  const double step = n > 1 ? fov / (n - 1) : 0.0;
  for (int i = 0; i < n; ++i) {
    const uint8_t b = ByteAt(input, kLineExtractionHeaderBytes + i);
    double r;
    switch (b) {
      case 0xFF:
        r = std::numeric_limits<double>::quiet_NaN();
        break;
      case 0xFE:
        r = std::numeric_limits<double>::infinity();
        break;
      case 0xFD:
        r = -std::numeric_limits<double>::infinity();
        break;
      case 0xFC:
        r = scan->max_range_m;
        break;
      case 0xFB:
        r = -level;
        break;
      case 0xFA:
        r = 0.0;
        break;
      case 0xF9:
        r = scan->min_range_m;
        break;
      case 0xF8:
        r = std::nextafter(scan->max_range_m, 0.0);
        break;
      default:
        level += (static_cast<int>(b) - 124) * range_step;
        r = level;
    }
    scan->ranges_m[i] = r;
    const int k = mode == 5 ? i / 2 * 2 : i;
    scan->bearings_rad[i] =
        mode == 4 ? first + fov - k * step : first + k * step;
  }
  if (n > 0 && (mode == 6 || mode == 7)) {
    scan->bearings_rad[h[5] % n] =
        mode == 6 ? std::numeric_limits<double>::quiet_NaN()
                  : std::numeric_limits<double>::infinity();
  }
}

namespace {

std::string Describe(const LineObservation& o) {
  std::ostringstream os;
  os.precision(17);
  os << "line (" << o.line(0) << ", " << o.line(1) << ") beams ["
     << o.first_beam << ", " << o.last_beam << "] points " << o.num_points
     << " ends (" << o.endpoint_a.transpose() << ") ("
     << o.endpoint_b.transpose() << ") rms " << o.rms_residual_m << " cov ["
     << o.covariance(0, 0) << " " << o.covariance(0, 1) << "; "
     << o.covariance(1, 0) << " " << o.covariance(1, 1) << "]";
  return os.str();
}

}  // namespace

std::string CheckLineExtraction(std::string_view input) {
  LaserScan scan;
  LineExtractionOptions options;
  DecodeLineExtractionInput(input, &scan, &options);
  std::string error;
  if (!options.IsValid(&error))
    return "the decoder made invalid options: " + error;
  bool finite_bearings = true;
  for (double b : scan.bearings_rad) finite_bearings &= std::isfinite(b);

  LineObservation sentinel;
  sentinel.num_points = 424242;
  std::vector<LineObservation> lines = {sentinel};
  const Status s = ExtractLines(scan, options, &lines);
  if (!s.ok()) {
    if (finite_bearings)
      return "ExtractLines rejected a valid scan: " + s.message();
    if (s.message().empty() || s.message().find('\n') != std::string::npos) {
      return "ExtractLines error is empty or not one line: " + s.message();
    }
    if (lines.size() != 1 || lines[0].num_points != 424242) {
      return "ExtractLines failed but changed its output";
    }
    return "";
  }
  const int n = scan.size();
  // Slack for rounding: ranges are at most 81 m.
  constexpr double kTolerance = 1e-6;
  std::string far_end_point;
  for (size_t i = 0; i < lines.size(); ++i) {
    const LineObservation& o = lines[i];
    // Built only when a check fails: formatting every line's numbers took a
    // sixth of the harness's time.
    const auto what = [&] {
      return "line #" + std::to_string(i) + " " + Describe(o);
    };
    if (!o.line.allFinite() || !o.covariance.allFinite() ||
        !o.endpoint_a.allFinite() || !o.endpoint_b.allFinite() ||
        !std::isfinite(o.rms_residual_m)) {
      return what() + ": not finite";
    }
    if (!IsWrapped(o.line(0))) return what() + ": alpha not in (-pi, pi]";
    if (o.line(1) < 0.0) return what() + ": d < 0";
    if (o.covariance(0, 1) != o.covariance(1, 0)) {
      return what() + ": covariance not symmetric";
    }
    Eigen::LLT<Eigen::Matrix2d> llt(o.covariance);
    if (llt.info() != Eigen::Success ||
        !Eigen::Matrix2d(llt.matrixL()).allFinite() ||
        !(o.covariance.determinant() > 0.0)) {
      return what() + ": covariance not positive definite";
    }
    if (o.first_beam < 0 || o.last_beam >= n || o.first_beam > o.last_beam) {
      return what() + ": beams outside the scan of " + std::to_string(n);
    }
    if (!scan.IsReturn(o.first_beam) || !scan.IsReturn(o.last_beam)) {
      return what() + ": first or last beam is not a return";
    }
    // Split shares the split beam between the two halves, so neighbouring
    // lines may share one end beam (a corner), no more.
    if (i > 0 && (o.first_beam < lines[i - 1].last_beam ||
                  o.last_beam <= lines[i - 1].last_beam)) {
      return what() + ": overlaps or precedes the previous line";
    }
    if (o.num_points < options.min_points ||
        o.num_points > o.last_beam - o.first_beam + 1) {
      return what() + ": point count outside [min_points, beams]";
    }
    if (o.length() < options.min_length_m)
      return what() + ": shorter than min_length_m";
    if (o.rms_residual_m < 0.0 ||
        o.rms_residual_m > options.max_rms_sigma * options.sigma_range_m) {
      return what() + ": RMS residual above max_rms_sigma * sigma_range_m";
    }
    const Eigen::Vector2d normal(std::cos(o.line(0)), std::sin(o.line(0)));
    for (const Eigen::Vector2d* e : {&o.endpoint_a, &o.endpoint_b}) {
      if (std::abs(normal.dot(*e) - o.line(1)) > kTolerance) {
        return what() + ": end point not on the line";
      }
    }
    // The end points are the first and last beams' points projected onto
    // the line: they lie next to what the laser measured.
    const Eigen::Vector2d pa =
        TransformPoint<double>(scan.T_robot_sensor, scan.Point(o.first_beam));
    const Eigen::Vector2d pb =
        TransformPoint<double>(scan.T_robot_sensor, scan.Point(o.last_beam));
    const double near = 3.0 * options.sigma_range_m + kTolerance;
    // Reported after the other checks of every line, so that it does not
    // hide them.
    if (far_end_point.empty() && ((o.endpoint_a - pa).norm() > near ||
                                  (o.endpoint_b - pb).norm() > near)) {
      far_end_point =
          what() +
          ": an end point is more than 3 sigma_r from its beam's point";
    }
  }
  return far_end_point;
}

}  // namespace fuzz
}  // namespace splam
