// Exhaustive Expansion Tree Search (EETS, thesis 3.7.1) over a discrete set
// of controls for one or several agents planned jointly.
//
// The engine is generic: a Model supplies the per-agent prediction of one
// held control and the fusion of the agents' predictions into a joint
// belief, plus the objective. Concept (all const):
//
//   using AgentNode = ...;   // one agent after a control (pose, what it saw)
//   using JointNode = ...;   // the joint belief after one step of all agents
//   int num_agents();
//   int num_options(int agent);                       // N_omega of the agent
//   AgentNode RootAgent(int agent);
//   JointNode RootJoint();
//   // Applies `option` for `hold` unit steps. false = infeasible (the
//   // branch enters a no-go zone): the subtree is pruned (Fig 3-2).
//   bool PredictAgent(int agent, const AgentNode& parent, int option,
//                     int hold, AgentNode* child);
//   // child = parent fused with one child per agent (children[a]).
//   void Update(const JointNode& parent, const AgentNode* const* children,
//               JointNode* child);
//   double Value(const JointNode&);   // objective, larger = better
//   double Gain(const JointNode&);    // information gained since the root
//
// Each agent's own tree (N^d nodes at depth d) is expanded once, and each
// node of the joint tree ((prod_a N_a)^d nodes at depth d) is fused once from
// its parent: prefixes are shared, never recomputed per leaf. The joint tree
// is searched depth first with one buffer per depth, so memory is
// O(depth + agent trees).
//
// Stop logic: if no feasible leaf gains more than `min_gain`, the horizon is
// doubled by holding every control for two unit steps (Fig 3-3), up to
// `max_doublings` times; if still nothing gains, a feasible first control is
// drawn at random (seeded, deterministic). Threads split the first-level
// branches into contiguous chunks; the merge keeps the earliest branch on
// ties, so the answer is the same for any thread count.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace splam {

enum class StopReason {
  kSearched,           ///< best leaf of the D-step tree
  kHorizonDoubled,     ///< nothing gained at D; best leaf with held controls
  kRandomFeasible,     ///< nothing gained even after doubling: random pick
  kNoFeasibleControl,  ///< every branch is pruned; control is a best effort
};

inline const char* StopReasonName(StopReason reason) {
  switch (reason) {
    case StopReason::kSearched:
      return "searched";
    case StopReason::kHorizonDoubled:
      return "horizon_doubled";
    case StopReason::kRandomFeasible:
      return "random_feasible";
    case StopReason::kNoFeasibleControl:
      return "no_feasible_control";
  }
  return "?";
}

struct EetsOptions {
  int horizon = 3;        ///< D: tree depth in held controls.
  int max_doublings = 1;  ///< how often the hold may double (1 -> hold 2).
  double min_gain = 0.0;  ///< a leaf "gains" iff Gain > min_gain.
  /// Among leaves of exactly equal value, prefer the one that gains most
  /// (else the earliest). A min-over-targets objective is flat while its
  /// worst target is out of reach of every branch; this keeps the others'
  /// information from being thrown away then.
  bool break_ties_by_gain = false;
  int num_threads = 2;
  /// Threads are used only when the joint tree has at least this many leaves
  /// per thread (starting a thread costs ~20 us).
  int64_t min_leaves_per_thread = 20000;
  uint64_t seed = 1;  ///< for the random feasible fallback.
  /// false = naive EETS: every leaf is recomputed from the root (benchmark
  /// baseline for the prefix-sharing speed-up). Single-threaded.
  bool share_prefixes = true;

  bool IsValid(std::string* error) const {
    if (horizon < 1 || horizon > 12) {
      *error = "horizon must be in [1, 12]";
      return false;
    }
    if (max_doublings < 0 || max_doublings > 4) {
      *error = "max_doublings must be in [0, 4]";
      return false;
    }
    if (!(min_gain >= 0.0)) {
      *error = "min_gain must be >= 0";
      return false;
    }
    if (num_threads < 1 || num_threads > 64) {
      *error = "num_threads must be in [1, 64]";
      return false;
    }
    return true;
  }
};

/// The largest search RunEets takes on. Each agent's tree is stored whole
/// (kMaxAgentTreeBytes), the joint tree's first level keeps a record per
/// branch (kMaxFirstLevelBranches), and every joint leaf is visited
/// (kMaxJointLeaves: about a minute per plan at the 2-robot bearing model's
/// 18 ns per leaf; the single-agent point-SLAM model reaches the tree limit
/// first, at about 3e7 leaves or 2 minutes at its 4 us per leaf). Beyond
/// these a search would fail to allocate or not end in any useful time, so
/// planners reject it with EetsSearchFits before searching.
struct EetsLimits {
  static constexpr double kMaxAgentTreeBytes = 1024.0 * 1024.0 * 1024.0;
  static constexpr double kMaxFirstLevelBranches = 1024.0 * 1024.0;
  static constexpr double kMaxJointLeaves = 4294967296.0;  // 2^32
};

/// Whether a search of `horizon` levels, where agent a has num_options[a]
/// controls and each stored agent node takes `agent_node_bytes`, is within
/// EetsLimits; if not, `error` says which limit and by how much.
inline bool EetsSizeFits(int horizon, const std::vector<int>& num_options,
                         double agent_node_bytes, std::string* error) {
  auto text = [](double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), x < 1e6 ? "%.0f" : "%.3g", x);
    return std::string(buffer);
  };
  double first = 1.0;
  for (size_t a = 0; a < num_options.size(); ++a) {
    const double n = static_cast<double>(num_options[a]);
    double nodes = 1.0, level = 1.0;  // the root, then N^d nodes at depth d
    for (int d = 1; d <= horizon; ++d) nodes += (level *= n);
    const double bytes = nodes * agent_node_bytes;
    if (bytes > EetsLimits::kMaxAgentTreeBytes) {
      const std::string whose = num_options.size() == 1
                                    ? std::string("the")
                                    : "agent " + std::to_string(a) + "'s";
      *error = "the search is too large: " + whose + " tree of " +
               std::to_string(num_options[a]) + " options to " +
               std::to_string(horizon) + " levels has " + text(nodes) +
               " nodes (" + text(bytes / 1048576.0) +
               " MiB; at most 1024 MiB); use fewer options or a shorter "
               "horizon";
      return false;
    }
    first *= n;
  }
  if (first > EetsLimits::kMaxFirstLevelBranches) {
    *error = "the search is too large: " + std::to_string(num_options.size()) +
             " agents planned jointly " + "have " + text(first) +
             " joint controls per step (at most 1048576); use fewer agents "
             "or options";
    return false;
  }
  double leaves = 1.0;
  for (int d = 0; d < horizon; ++d) leaves *= first;
  if (leaves > EetsLimits::kMaxJointLeaves) {
    *error = "the search is too large: " + text(first) +
             " joint controls per step over " + std::to_string(horizon) +
             " levels make " + text(leaves) +
             " leaves (at most 4.29e+09); use a shorter horizon, fewer "
             "options or fewer agents";
    return false;
  }
  return true;
}

/// EetsSizeFits for `model` (the Model concept at the top of this file) at
/// `horizon`.
template <class Model>
bool EetsSearchFits(const Model& model, int horizon, std::string* error) {
  std::vector<int> num_options;
  for (int a = 0; a < model.num_agents(); ++a) {
    num_options.push_back(model.num_options(a));
  }
  return EetsSizeFits(horizon, num_options,
                      sizeof(typename Model::AgentNode) + 1.0, error);
}

struct PlanSummary {
  int64_t tree_nodes = 0;  ///< joint nodes fused (all attempts)
  /// Per-agent control predictions (tree nodes; with refinement also its
  /// agent-step predictions, refine_predictions).
  int64_t agent_predictions = 0;
  int64_t predictions = 0;  ///< tree_nodes + agent_predictions
  int64_t leaves = 0;       ///< feasible leaves evaluated
  int64_t pruned = 0;       ///< joint branches cut at an infeasible step
  double root_value = 0.0;  ///< objective of the current belief
  double best_value = -std::numeric_limits<double>::infinity();
  double best_gain = 0.0;  ///< largest Gain over feasible leaves
  int hold_steps = 1;      ///< unit steps per control of the plan
  int attempts = 0;        ///< 1 + horizon doublings tried
  int threads_used = 1;
  StopReason stop_reason = StopReason::kSearched;
  /// With kNoFeasibleControl: the planner's own position already violated a
  /// constraint, and the control is a way out of it rather than the plain
  /// stop-and-turn (planning/point_active_slam.h FallbackControl).
  bool escape = false;
  double plan_ms = 0.0;
  /// Filled by planners that refine the EETS answer.
  double eets_value = std::numeric_limits<double>::quiet_NaN();
  bool refined = false;
  int64_t refine_predictions = 0;  ///< included in agent_predictions
};

struct EetsResult {
  /// [depth][agent] option index; each held for summary.hold_steps steps.
  std::vector<std::vector<int>> options;
  PlanSummary summary;
};

namespace eets_internal {

template <class Model>
struct AgentTree {
  int num_options = 0;
  // nodes[d][i]: depth d, index i = parent_index * num_options + option.
  std::vector<std::vector<typename Model::AgentNode>> nodes;
  std::vector<std::vector<char>> feasible;
};

template <class Model>
AgentTree<Model> BuildAgentTree(const Model& model, int agent, int depth,
                                int hold, int64_t* predictions) {
  AgentTree<Model> tree;
  tree.num_options = model.num_options(agent);
  tree.nodes.resize(depth + 1);
  tree.feasible.resize(depth + 1);
  tree.nodes[0].push_back(model.RootAgent(agent));
  tree.feasible[0].push_back(1);
  for (int d = 1; d <= depth; ++d) {
    const size_t parents = tree.nodes[d - 1].size();
    tree.nodes[d].resize(parents * tree.num_options);
    tree.feasible[d].assign(parents * tree.num_options, 0);
    for (size_t p = 0; p < parents; ++p) {
      if (!tree.feasible[d - 1][p]) continue;
      for (int k = 0; k < tree.num_options; ++k) {
        const size_t i = p * tree.num_options + k;
        tree.feasible[d][i] = model.PredictAgent(agent, tree.nodes[d - 1][p], k,
                                                 hold, &tree.nodes[d][i]);
        ++*predictions;
      }
    }
  }
  return tree;
}

// Whether a leaf (value, gain) beats the best so far; later leaves win only
// strictly, so the earliest wins exact ties.
inline bool BetterLeaf(bool break_ties_by_gain, double value, double gain,
                       double best_value, double best_gain) {
  return value > best_value ||
         (break_ties_by_gain && value == best_value && gain > best_gain);
}

// Depth-first search of the joint tree below one range of first-level
// branches, with per-depth buffers.
template <class Model>
class JointSearch {
 public:
  using AgentNode = typename Model::AgentNode;
  using JointNode = typename Model::JointNode;

  JointSearch(const Model& model, const std::vector<AgentTree<Model>>& trees,
              int depth, bool break_ties_by_gain = false)
      : model_(model),
        trees_(trees),
        depth_(depth),
        break_ties_by_gain_(break_ties_by_gain),
        agents_(static_cast<int>(trees.size())),
        buffers_(depth + 1),
        agent_index_((depth + 1) * trees.size(), 0),
        children_(trees.size(), nullptr),
        path_(depth, 0) {
    joint_options_ = 1;
    for (const auto& t : trees_) joint_options_ *= t.num_options;
    buffers_[0] = model_.RootJoint();
  }

  int64_t joint_options() const { return joint_options_; }

  void Run(int64_t first_begin, int64_t first_end,
           std::vector<char>* first_level_has_leaf,
           std::vector<std::vector<int64_t>>* first_leaf) {
    for (int64_t c = first_begin; c < first_end; ++c) {
      first_leaf_.clear();
      const int64_t leaves_before = leaves;
      Child(0, c);
      (*first_level_has_leaf)[c] = leaves > leaves_before;
      (*first_leaf)[c] = first_leaf_;
    }
  }

  int64_t nodes = 0;
  int64_t leaves = 0;
  int64_t pruned = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  double best_gain = -std::numeric_limits<double>::infinity();
  double best_leaf_gain = -std::numeric_limits<double>::infinity();
  std::vector<int64_t> best_path;

 private:
  void Child(int d, int64_t c) {
    int64_t rest = c;
    const int64_t* parent_index = &agent_index_[d * agents_];
    int64_t* child_index = &agent_index_[(d + 1) * agents_];
    for (int a = 0; a < agents_; ++a) {
      const int n = trees_[a].num_options;
      const int64_t i = parent_index[a] * n + rest % n;
      rest /= n;
      if (!trees_[a].feasible[d + 1][i]) {
        ++pruned;
        return;
      }
      child_index[a] = i;
      children_[a] = &trees_[a].nodes[d + 1][i];
    }
    model_.Update(buffers_[d], children_.data(), &buffers_[d + 1]);
    ++nodes;
    path_[d] = c;
    if (d + 1 == depth_) {
      ++leaves;
      if (first_leaf_.empty()) first_leaf_ = path_;
      const double value = model_.Value(buffers_[d + 1]);
      const double gain = model_.Gain(buffers_[d + 1]);
      best_gain = std::max(best_gain, gain);
      // Strict: the earliest leaf wins ties (unless one gains more).
      if (BetterLeaf(break_ties_by_gain_, value, gain, best_value,
                     best_leaf_gain)) {
        best_value = value;
        best_leaf_gain = gain;
        best_path = path_;
      }
      return;
    }
    for (int64_t cc = 0; cc < joint_options_; ++cc) Child(d + 1, cc);
  }

  const Model& model_;
  const std::vector<AgentTree<Model>>& trees_;
  int depth_;
  bool break_ties_by_gain_;
  int agents_;
  int64_t joint_options_ = 1;
  std::vector<JointNode> buffers_;
  std::vector<int64_t> agent_index_;
  std::vector<const AgentNode*> children_;
  std::vector<int64_t> path_;
  std::vector<int64_t> first_leaf_;
};

struct AttemptResult {
  int64_t leaves = 0;
  double best_value = -std::numeric_limits<double>::infinity();
  double best_gain = -std::numeric_limits<double>::infinity();
  double best_leaf_gain = -std::numeric_limits<double>::infinity();
  std::vector<int64_t> best_path;
  std::vector<char> first_level_has_leaf;
  /// Per first-level branch, its first feasible leaf (empty if none).
  std::vector<std::vector<int64_t>> first_leaf;
};

template <class Model>
AttemptResult SharedAttempt(const Model& model, const EetsOptions& options,
                            int hold, PlanSummary* summary) {
  const int depth = options.horizon;
  std::vector<AgentTree<Model>> trees;
  for (int a = 0; a < model.num_agents(); ++a) {
    trees.push_back(
        BuildAgentTree(model, a, depth, hold, &summary->agent_predictions));
  }
  JointSearch<Model> probe(model, trees, depth);
  const int64_t first = probe.joint_options();
  double leaves_estimate = 1.0;
  for (int d = 0; d < depth; ++d) leaves_estimate *= static_cast<double>(first);
  int threads = static_cast<int>(std::min<double>(
      {static_cast<double>(options.num_threads), static_cast<double>(first),
       leaves_estimate / static_cast<double>(std::max<int64_t>(
                             1, options.min_leaves_per_thread))}));
  threads = std::max(threads, 1);
  summary->threads_used = std::max(summary->threads_used, threads);

  AttemptResult result;
  result.first_level_has_leaf.assign(first, 0);
  result.first_leaf.assign(first, {});
  std::vector<JointSearch<Model>> searches;
  searches.reserve(threads);
  for (int t = 0; t < threads; ++t) {
    searches.emplace_back(model, trees, depth, options.break_ties_by_gain);
  }
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    const int64_t begin = first * t / threads;
    const int64_t end = first * (t + 1) / threads;
    auto work = [&searches, &result, t, begin, end] {
      searches[t].Run(begin, end, &result.first_level_has_leaf,
                      &result.first_leaf);
    };
    if (t + 1 == threads) {
      work();
    } else {
      workers.emplace_back(work);
    }
  }
  for (std::thread& w : workers) w.join();
  for (const JointSearch<Model>& s : searches) {  // in branch order
    summary->tree_nodes += s.nodes;
    summary->pruned += s.pruned;
    result.leaves += s.leaves;
    result.best_gain = std::max(result.best_gain, s.best_gain);
    if (BetterLeaf(options.break_ties_by_gain, s.best_value, s.best_leaf_gain,
                   result.best_value, result.best_leaf_gain)) {
      result.best_value = s.best_value;
      result.best_leaf_gain = s.best_leaf_gain;
      result.best_path = s.best_path;
    }
  }
  return result;
}

// Naive EETS: enumerate every leaf and recompute its branch from the root.
template <class Model>
AttemptResult NaiveAttempt(const Model& model, const EetsOptions& options,
                           int hold, PlanSummary* summary) {
  using AgentNode = typename Model::AgentNode;
  using JointNode = typename Model::JointNode;
  const int depth = options.horizon;
  const int agents = model.num_agents();
  int64_t first = 1;
  for (int a = 0; a < agents; ++a) first *= model.num_options(a);
  int64_t total = 1;
  for (int d = 0; d < depth; ++d) total *= first;
  AttemptResult result;
  result.first_level_has_leaf.assign(first, 0);
  result.first_leaf.assign(first, {});
  std::vector<AgentNode> current(agents), next(agents);
  std::vector<const AgentNode*> children(agents);
  JointNode joint, joint_next;
  std::vector<int64_t> path(depth);
  for (int64_t leaf = 0; leaf < total; ++leaf) {
    int64_t rest = leaf;
    for (int d = depth - 1; d >= 0; --d) {  // path[0] is the most significant
      path[d] = rest % first;
      rest /= first;
    }
    for (int a = 0; a < agents; ++a) current[a] = model.RootAgent(a);
    joint = model.RootJoint();
    bool feasible = true;
    for (int d = 0; d < depth && feasible; ++d) {
      int64_t c = path[d];
      for (int a = 0; a < agents; ++a) {
        const int n = model.num_options(a);
        ++summary->agent_predictions;
        if (!model.PredictAgent(a, current[a], static_cast<int>(c % n), hold,
                                &next[a])) {
          feasible = false;
          break;
        }
        c /= n;
        children[a] = &next[a];
      }
      if (!feasible) {
        ++summary->pruned;
        break;
      }
      model.Update(joint, children.data(), &joint_next);
      ++summary->tree_nodes;
      std::swap(joint, joint_next);
      std::swap(current, next);
    }
    if (!feasible) continue;
    ++result.leaves;
    if (!result.first_level_has_leaf[path[0]])
      result.first_leaf[path[0]] = path;
    result.first_level_has_leaf[path[0]] = 1;
    const double value = model.Value(joint);
    const double gain = model.Gain(joint);
    result.best_gain = std::max(result.best_gain, gain);
    if (BetterLeaf(options.break_ties_by_gain, value, gain, result.best_value,
                   result.best_leaf_gain)) {
      result.best_value = value;
      result.best_leaf_gain = gain;
      result.best_path = path;
    }
  }
  return result;
}

template <class Model>
std::vector<std::vector<int>> Decode(const Model& model,
                                     const std::vector<int64_t>& path) {
  std::vector<std::vector<int>> options;
  for (int64_t c : path) {
    std::vector<int> per_agent(model.num_agents());
    for (int a = 0; a < model.num_agents(); ++a) {
      const int n = model.num_options(a);
      per_agent[a] = static_cast<int>(c % n);
      c /= n;
    }
    options.push_back(per_agent);
  }
  return options;
}

}  // namespace eets_internal

/// Runs EETS. Options must be valid (CHECKed by callers via IsValid), and
/// the search within EetsLimits (EetsSearchFits).
template <class Model>
EetsResult RunEets(const Model& model, const EetsOptions& options) {
  using namespace eets_internal;
  const auto start = std::chrono::steady_clock::now();
  EetsResult result;
  PlanSummary& summary = result.summary;
  summary.root_value = model.Value(model.RootJoint());
  AttemptResult first_attempt;  // hold 1
  int hold = 1;
  bool found = false;
  for (int attempt = 0; attempt <= options.max_doublings; ++attempt) {
    ++summary.attempts;
    const AttemptResult r = options.share_prefixes
                                ? SharedAttempt(model, options, hold, &summary)
                                : NaiveAttempt(model, options, hold, &summary);
    summary.leaves += r.leaves;
    if (attempt == 0) first_attempt = r;
    if (r.leaves == 0) break;  // longer holds would not be any more feasible
    if (r.best_gain > options.min_gain) {
      result.options = Decode(model, r.best_path);
      summary.best_value = r.best_value;
      summary.best_gain = r.best_gain;
      summary.hold_steps = hold;
      summary.stop_reason =
          attempt == 0 ? StopReason::kSearched : StopReason::kHorizonDoubled;
      found = true;
      break;
    }
    summary.best_gain = std::max(summary.best_gain, r.best_gain);
    hold *= 2;
  }
  if (!found) {
    std::vector<int64_t> feasible;
    for (size_t c = 0; c < first_attempt.first_level_has_leaf.size(); ++c) {
      if (first_attempt.first_level_has_leaf[c]) {
        feasible.push_back(static_cast<int64_t>(c));
      }
    }
    if (feasible.empty()) {
      summary.stop_reason = StopReason::kNoFeasibleControl;
      result.options = Decode(model, std::vector<int64_t>(options.horizon, 0));
    } else {
      // A random feasible first control, continued by its first feasible
      // leaf so that the whole returned sequence is feasible.
      std::mt19937_64 rng(options.seed);
      std::uniform_int_distribution<size_t> pick(0, feasible.size() - 1);
      const int64_t chosen = feasible[pick(rng)];
      summary.stop_reason = StopReason::kRandomFeasible;
      result.options = Decode(model, first_attempt.first_leaf[chosen]);
    }
    summary.best_value = summary.root_value;
    summary.hold_steps = 1;
  }
  summary.predictions = summary.tree_nodes + summary.agent_predictions;
  summary.plan_ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start)
                        .count();
  return result;
}

}  // namespace splam
