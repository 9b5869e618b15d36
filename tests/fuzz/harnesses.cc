#include "tests/fuzz/harnesses.h"

#include <glog/logging.h>
#include <unistd.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <filesystem>
#include <fstream>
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
#include "datasets/victoria_park_reader.h"
#include "factors/angle.h"
#include "factors/graph.h"
#include "factors/status.h"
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
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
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
      return what + ": information has a NaN Cholesky factor (not positive "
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
      if (!failure.empty()) failure = "a rejected input changed the graph: " + failure;
    }
    return failure;
  }
  return CheckGraph(graph, kSourceName, lines,
                    reader == Reader::kVictoriaPark);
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
  if (!w.ok()) return "WriteG2o rejected a graph the reader accepted: " + w.message();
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

std::string CheckFormat(std::string_view input, const std::string& scratch_path) {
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
    if (!failure.empty()) return "a rejected file changed the graph: " + failure;
    return "";
  }
  if (detected != DatasetFormat::kG2o && detected != DatasetFormat::kVictoriaPark) {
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
  if (!failure.empty()) return "ReadDataset and the stream parser differ: " + failure;
  failure = r.ok() ? CheckGraph(via_file, scratch_path, lines,
                                reader == Reader::kVictoriaPark)
                   : CheckErrorMessage(r, scratch_path, lines);
  if (!failure.empty()) return "ReadDataset: " + failure;
  // The first tag belongs to one format only: the other reader must refuse.
  Graph other;
  const Status o = Parse(reader == Reader::kG2o ? Reader::kVictoriaPark
                                                : Reader::kG2o,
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
    if (s.message().compare(0, std::string(kSourceName).size(), kSourceName) != 0) {
      *failure = "CompleteInitialGuess error does not name the source: " + s.message();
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
    if (!l.has_initial) *failure = "CompleteInitialGuess left a landmark without value";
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
  path_ = (dir / ("splam-fuzz-" + tag + "-" + std::to_string(getpid()))).string();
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
    if (s.message().empty()) return "RunIncremental failed with an empty message";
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

}  // namespace fuzz
}  // namespace splam
