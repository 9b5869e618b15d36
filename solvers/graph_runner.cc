#include "solvers/graph_runner.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <sstream>
#include <unordered_map>

namespace splam {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

std::string EdgeWhere(const Graph& graph, const Edge& e) {
  std::ostringstream os;
  os << graph.source;
  if (e.source_line > 0) os << ":" << e.source_line;
  return os.str();
}

// Union-find over pose indices, for one gauge per connected component.
struct Components {
  std::vector<int> parent;
  explicit Components(int n) : parent(n) {
    std::iota(parent.begin(), parent.end(), 0);
  }
  int Find(int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void Join(int a, int b) { parent[Find(a)] = Find(b); }
};

// The pose index of each component's first pose that needs a constant gauge
// (components with a pose prior are fixed by it).
std::vector<int> GaugePoses(const Graph& graph,
                            const std::unordered_map<PoseId, int>& index) {
  const int n = static_cast<int>(graph.poses.size());
  Components c(n);
  std::unordered_map<LandmarkId, int> landmark_pose;
  std::vector<bool> has_prior(n, false);
  for (const Edge& e : graph.edges) {
    auto a = index.find(e.pose);
    if (a == index.end()) continue;
    if (e.kind == EdgeKind::kPosePrior) {
      has_prior[a->second] = true;
    } else if (e.kind == EdgeKind::kRelativePose) {
      auto b = index.find(e.other);
      if (b != index.end()) c.Join(a->second, b->second);
    } else {
      auto [it, inserted] = landmark_pose.emplace(e.other, a->second);
      if (!inserted) c.Join(a->second, it->second);
    }
  }
  std::vector<bool> root_has_prior(n, false);
  for (int i = 0; i < n; ++i) {
    if (has_prior[i]) root_has_prior[c.Find(i)] = true;
  }
  for (PoseId id : graph.fixed_poses) {
    auto it = index.find(id);
    if (it != index.end()) root_has_prior[c.Find(it->second)] = true;
  }
  std::vector<int> gauge;
  std::vector<bool> seen(n, false);
  for (int i = 0; i < n; ++i) {
    const int r = c.Find(i);
    if (seen[r]) continue;
    seen[r] = true;
    if (!root_has_prior[r]) gauge.push_back(i);
  }
  return gauge;
}

int CountComponents(const Graph& graph,
                    const std::unordered_map<PoseId, int>& index) {
  const int n = static_cast<int>(graph.poses.size());
  Components c(n);
  std::unordered_map<LandmarkId, int> landmark_pose;
  for (const Edge& e : graph.edges) {
    auto a = index.find(e.pose);
    if (a == index.end() || e.kind == EdgeKind::kPosePrior) continue;
    if (e.kind == EdgeKind::kRelativePose) {
      auto b = index.find(e.other);
      if (b != index.end()) c.Join(a->second, b->second);
    } else {
      auto [it, inserted] = landmark_pose.emplace(e.other, a->second);
      if (!inserted) c.Join(a->second, it->second);
    }
  }
  int count = 0;
  for (int i = 0; i < n; ++i) count += c.Find(i) == i;
  return count;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t k =
      std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  return v[k];
}

Status AddLandmarkVertex(const Graph& graph, const LandmarkVertex& l,
                         Smoother* smoother) {
  (void)graph;
  return smoother->AddLandmark(l.id, l.kind,
                               l.has_initial ? &l.initial : nullptr);
}

}  // namespace

Status ApplyMarginalizationPolicy(const MarginalizationOptions& m, int k,
                                  const UpdateSummary& u, Smoother* smoother,
                                  RunSummary* summary) {
  if (m.policy == MarginalizationPolicy::kNone) return Status::Ok();
  const std::vector<PoseId> active = smoother->ActivePoses();
  std::vector<PoseId> candidates;  // oldest first, anchor excluded
  for (PoseId id : active) {
    if (!smoother->IsConstant(id)) candidates.push_back(id);
  }
  int keep = 0;
  switch (m.policy) {
    case MarginalizationPolicy::kFixedLag:
      keep = m.lag;
      break;
    case MarginalizationPolicy::kEveryK:
      if ((k + 1) % m.every != 0) return Status::Ok();
      keep = 1;
      break;
    case MarginalizationPolicy::kOpportunistic: {
      keep = m.lag;
      const bool too_many = static_cast<int>(candidates.size()) > 4 * m.lag;
      bool trigger = too_many || u.escalations > 0;
      if (!trigger && static_cast<int>(candidates.size()) > m.lag) {
        Eigen::MatrixXd cov;
        if (smoother->MarginalCovariance({active.back()}, {}, &cov).ok()) {
          const double largest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(
                                     cov.topLeftCorner<2, 2>())
                                     .eigenvalues()
                                     .maxCoeff();
          trigger = std::sqrt(std::max(0.0, largest)) < m.max_position_sigma_m;
        }
      }
      if (!trigger) return Status::Ok();
      break;
    }
    case MarginalizationPolicy::kNone:
      return Status::Ok();
  }
  if (static_cast<int>(candidates.size()) <= keep) return Status::Ok();
  candidates.resize(candidates.size() - keep);
  Status s = smoother->Marginalize(
      candidates, m.landmarks ? LandmarkMarginalization::kMarginaliseUnseen
                              : LandmarkMarginalization::kKeep);
  if (!s.ok()) return s;
  summary->marginalised_poses += static_cast<int>(candidates.size());
  ++summary->marginalisations;
  return Status::Ok();
}

bool MarginalizationOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (lag < 1) os << "lag must be >= 1; ";
  if (every < 1) os << "every must be >= 1; ";
  if (!(max_position_sigma_m > 0.0)) os << "max_position_sigma_m must be > 0; ";
  if (error != nullptr) *error = os.str();
  return os.str().empty();
}

Status ParseMarginalizationPolicy(const std::string& spec,
                                  MarginalizationOptions* options) {
  MarginalizationOptions out;
  static const std::string kLandmarks = "+landmarks";
  std::string base = spec;
  if (base.size() > kLandmarks.size() &&
      base.compare(base.size() - kLandmarks.size(), kLandmarks.size(),
                   kLandmarks) == 0) {
    base.resize(base.size() - kLandmarks.size());
    out.landmarks = true;
  }
  const size_t colon = base.find(':');
  const std::string name = base.substr(0, colon);
  const std::string arg =
      colon == std::string::npos ? "" : base.substr(colon + 1);
  char* end = nullptr;
  const double value = arg.empty() ? 0.0 : std::strtod(arg.c_str(), &end);
  const bool arg_ok =
      arg.empty() || (end != nullptr && *end == '\0' && value > 0);
  const bool integer = value == std::floor(value) && value < 1e9;
  if (!arg_ok) {
    return Status::Error("marginalisation policy '" + spec +
                         "': the value after ':' must be a positive number");
  }
  if (name == "full" && arg.empty() && !out.landmarks) {
    out.policy = MarginalizationPolicy::kNone;
  } else if (name == "lag" && !arg.empty() && integer) {
    out.policy = MarginalizationPolicy::kFixedLag;
    out.lag = static_cast<int>(value);
  } else if (name == "every" && !arg.empty() && integer) {
    out.policy = MarginalizationPolicy::kEveryK;
    out.every = static_cast<int>(value);
  } else if (name == "opportunistic") {
    out.policy = MarginalizationPolicy::kOpportunistic;
    if (!arg.empty()) out.max_position_sigma_m = value;
  } else {
    return Status::Error("unknown marginalisation policy '" + spec +
                         "' (expected full, lag:K, every:K, opportunistic or "
                         "opportunistic:SIGMA_M, the last four optionally with "
                         "a '+landmarks' suffix)");
  }
  *options = out;
  return Status::Ok();
}

Status LoadGraph(const Graph& graph, Smoother* smoother, int* components) {
  std::unordered_map<PoseId, int> index;
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    const PoseVertex& p = graph.poses[i];
    if (!p.has_initial) {
      return Status::Error(graph.source + ": pose " + std::to_string(p.id) +
                           " has no initial value");
    }
    Status s = smoother->AddPose(p.id, p.initial);
    if (!s.ok()) return Status::Error(graph.source + ": " + s.message());
    index[p.id] = static_cast<int>(i);
  }
  for (const LandmarkVertex& l : graph.landmarks) {
    Status s = AddLandmarkVertex(graph, l, smoother);
    if (!s.ok()) return Status::Error(graph.source + ": " + s.message());
  }
  for (const Edge& e : graph.edges) {
    Status s = smoother->AddEdge(e);
    if (!s.ok()) return Status::Error(EdgeWhere(graph, e) + ": " + s.message());
  }
  for (int i : GaugePoses(graph, index)) {
    Status s = smoother->SetPoseConstant(graph.poses[i].id);
    if (!s.ok()) return s;
  }
  for (PoseId id : graph.fixed_poses) {  // g2o FIX lines
    Status s = smoother->SetPoseConstant(id);
    if (!s.ok()) return Status::Error(graph.source + ": FIX " + s.message());
  }
  if (components != nullptr) *components = CountComponents(graph, index);
  return Status::Ok();
}

Status RunBatch(const Graph& graph, const RunOptions& options,
                Smoother* smoother, RunSummary* summary) {
  *summary = RunSummary();
  Status s = LoadGraph(graph, smoother, &summary->components);
  if (!s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  const SolveSummary solve = smoother->Solve();
  summary->seconds = Seconds(start);
  summary->poses = smoother->num_poses();
  summary->landmarks = smoother->num_landmarks();
  summary->marginalised_landmarks = smoother->num_marginalised_landmarks();
  summary->restarted_landmarks = smoother->num_restarted_landmarks();
  summary->factors = smoother->num_factors();
  summary->initial_cost = solve.initial_cost;
  summary->final_cost = solve.final_cost;
  summary->iterations = solve.iterations;
  summary->converged = solve.converged;
  summary->message = solve.message;
  (void)options;
  if (!solve.usable) {
    return Status::Error(graph.source + ": solver failed: " + solve.message);
  }
  if (!std::isfinite(summary->final_cost)) {
    summary->converged = false;
    return Status::Error(graph.source + ": the cost is not finite (" +
                         std::to_string(summary->final_cost) +
                         "): the input's values overflow");
  }
  return Status::Ok();
}

Status RunIncremental(const Graph& graph, const RunOptions& options,
                      Smoother* smoother, RunSummary* summary) {
  *summary = RunSummary();
  std::unordered_map<PoseId, int> index;
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    index[graph.poses[i].id] = static_cast<int>(i);
  }
  std::unordered_map<LandmarkId, const LandmarkVertex*> landmark_vertex;
  for (const LandmarkVertex& l : graph.landmarks) landmark_vertex[l.id] = &l;

  // Step of an edge = the latest (in pose order) pose it touches.
  const int n = static_cast<int>(graph.poses.size());
  std::vector<std::vector<const Edge*>> step_edges(n);
  for (const Edge& e : graph.edges) {
    auto a = index.find(e.pose);
    if (a == index.end()) {
      return Status::Error(EdgeWhere(graph, e) + ": unknown pose " +
                           std::to_string(e.pose));
    }
    int step = a->second;
    if (e.kind == EdgeKind::kRelativePose) {
      auto b = index.find(e.other);
      if (b == index.end()) {
        return Status::Error(EdgeWhere(graph, e) + ": unknown pose " +
                             std::to_string(e.other));
      }
      step = std::max(step, b->second);
    }
    step_edges[step].push_back(&e);
  }
  const std::vector<int> gauge = GaugePoses(graph, index);
  std::vector<bool> is_gauge(n, false);
  for (int i : gauge) is_gauge[i] = true;
  for (PoseId id : graph.fixed_poses) {  // g2o FIX lines
    auto it = index.find(id);
    if (it != index.end()) is_gauge[it->second] = true;
  }
  summary->components = CountComponents(graph, index);

  // Cost of the graph's own initial guess, for the report (poses without one
  // are left out of the comparison: they are composed during the run).
  {
    bool complete =
        std::all_of(graph.poses.begin(), graph.poses.end(),
                    [](const PoseVertex& p) { return p.has_initial; });
    if (complete) {
      Smoother initial(options.smoother);
      if (LoadGraph(graph, &initial, nullptr).ok()) {
        summary->initial_cost = initial.Cost();
      }
    }
  }

  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    const PoseVertex& p = graph.poses[k];
    Status s = smoother->AddPose(
        p.id, p.has_initial ? p.initial : Eigen::Vector3d::Zero());
    if (!s.ok()) return Status::Error(graph.source + ": " + s.message());
    if (is_gauge[k]) smoother->SetPoseConstant(p.id);
    auto add_edge = [&](const Edge& e) {
      // A landmark marginalised earlier (policy "+landmarks") starts afresh.
      if (IsLandmarkEdge(e.kind) &&
          (!smoother->HasLandmark(e.other) ||
           smoother->IsLandmarkMarginalised(e.other))) {
        auto it = landmark_vertex.find(e.other);
        LandmarkVertex l;
        l.id = e.other;
        l.kind = e.kind == EdgeKind::kLine ? LandmarkKind::kLine
                                           : LandmarkKind::kPoint;
        if (it != landmark_vertex.end()) l = *it->second;
        // Incremental runs initialise landmarks from the current estimate.
        l.has_initial = false;
        Status added = AddLandmarkVertex(graph, l, smoother);
        if (!added.ok())
          return Status::Error(EdgeWhere(graph, e) + ": " + added.message());
      }
      if (smoother->IsMarginalised(e.pose) ||
          (e.kind == EdgeKind::kRelativePose &&
           smoother->IsMarginalised(e.other))) {
        ++summary->dropped_edges;  // reaches a marginalised pose
        return Status::Ok();
      }
      Status added = smoother->AddEdge(e);
      if (!added.ok())
        return Status::Error(EdgeWhere(graph, e) + ": " + added.message());
      return Status::Ok();
    };
    auto step_start = std::chrono::steady_clock::now();
    if (options.associate) {
      std::vector<Edge> observations;
      for (const Edge* e : step_edges[k]) {
        if (IsLandmarkEdge(e->kind) && e->pose == p.id) {
          observations.push_back(*e);
        } else {
          s = add_edge(*e);
          if (!s.ok()) return s;
        }
      }
      if (!observations.empty()) {
        smoother->Update();  // composes the new pose for the prediction
        s = options.associate(p.id, smoother, &observations);
        if (!s.ok()) {
          return Status::Error(graph.source + ": step " + std::to_string(k) +
                               ": " + s.message());
        }
        for (const Edge& e : observations) {
          s = add_edge(e);
          if (!s.ok()) return s;
        }
      }
    } else {
      for (const Edge* e : step_edges[k]) {
        s = add_edge(*e);
        if (!s.ok()) return s;
      }
      step_start = std::chrono::steady_clock::now();
    }
    const UpdateSummary u = smoother->Update();
    s = ApplyMarginalizationPolicy(options.marginalization, k, u, smoother,
                                   summary);
    if (!s.ok())
      return Status::Error(graph.source + ": step " + std::to_string(k) + ": " +
                           s.message());
    summary->step_ms.push_back(1e3 * Seconds(step_start));
    summary->iterations +=
        std::max(0, u.window.iterations) + std::max(0, u.full.iterations);
    switch (u.kind) {
      case UpdateSummary::Kind::kComposed:
        ++summary->composed_steps;
        break;
      case UpdateSummary::Kind::kWindow:
        ++summary->window_steps;
        break;
      case UpdateSummary::Kind::kFull:
        ++summary->full_steps;
        break;
      case UpdateSummary::Kind::kNothing:
        break;
    }
    if (options.progress) options.progress(k, n, u);
  }
  summary->steps = n;
  // Landmarks that no edge observes still belong to the output (batch loads
  // them too); they keep their initial value, or are left out if they have
  // none.
  for (const LandmarkVertex& l : graph.landmarks) {
    if (!smoother->HasLandmark(l.id) && l.has_initial) {
      Status s = smoother->AddLandmark(l.id, l.kind, &l.initial);
      if (!s.ok()) return Status::Error(graph.source + ": " + s.message());
    }
  }
  summary->cost_before_final_solve = smoother->Cost();
  SolveSummary final_solve;
  if (options.final_full_solve) {
    final_solve = smoother->Solve();
    summary->final_solve_seconds = final_solve.seconds;
    summary->iterations += std::max(0, final_solve.iterations);
    summary->converged = final_solve.converged;
    summary->message = final_solve.message;
  }
  summary->seconds = Seconds(start);
  summary->final_cost = smoother->Cost();
  summary->poses = smoother->num_poses();
  summary->landmarks = smoother->num_landmarks();
  summary->marginalised_landmarks = smoother->num_marginalised_landmarks();
  summary->restarted_landmarks = smoother->num_restarted_landmarks();
  summary->factors = smoother->num_factors();
  summary->max_step_ms =
      summary->step_ms.empty()
          ? 0.0
          : *std::max_element(summary->step_ms.begin(), summary->step_ms.end());
  summary->p50_step_ms = Percentile(summary->step_ms, 0.5);
  summary->p99_step_ms = Percentile(summary->step_ms, 0.99);
  if (options.final_full_solve && !final_solve.usable) {
    return Status::Error(graph.source +
                         ": final solve failed: " + final_solve.message);
  }
  if (!std::isfinite(summary->final_cost)) {
    summary->converged = false;
    return Status::Error(graph.source + ": the cost is not finite (" +
                         std::to_string(summary->final_cost) +
                         "): the input's values overflow");
  }
  return Status::Ok();
}

}  // namespace splam
