// EETS engine: exact optimum against brute force, prefix sharing counts,
// pruning, horizon doubling and the random feasible fallback, determinism
// across thread counts.
#include "planning/eets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "planning/target_planning.h"

namespace splam {
namespace {

// Agents on a line. Option k moves an agent by (k - (N-1)/2) per unit step;
// |position| > limit is infeasible. An agent "observes" (gains) when its
// position reaches `observe_at`. Value = gain + a small position-dependent
// term so that the optimum is unique and depends on the whole sequence.
struct LineModel {
  struct AgentNode {
    int position = 0;
    double gained = 0.0;
  };
  struct JointNode {
    double gained = 0.0;
    double shape = 0.0;
  };
  int agents = 2;
  int options = 3;
  int limit = 100;
  int observe_at = 1000;
  std::vector<int> start = {0, 0};

  int num_agents() const { return agents; }
  int num_options(int) const { return options; }
  AgentNode RootAgent(int a) const { return AgentNode{start[a], 0.0}; }
  JointNode RootJoint() const { return JointNode{}; }
  bool PredictAgent(int, const AgentNode& parent, int option, int hold,
                    AgentNode* child) const {
    child->position = parent.position;
    child->gained = 0.0;
    for (int h = 0; h < hold; ++h) {
      child->position += option - (options - 1) / 2;
      if (std::abs(child->position) > limit) return false;
      if (child->position >= observe_at) child->gained += 1.0;
    }
    return true;
  }
  void Update(const JointNode& parent, const AgentNode* const* children,
              JointNode* child) const {
    *child = parent;
    for (int a = 0; a < agents; ++a) {
      child->gained += children[a]->gained;
      // Order-dependent, so the best sequence is not just a best endpoint.
      child->shape =
          0.7 * child->shape + std::sin(1.3 * children[a]->position + 0.4 * a);
    }
  }
  double Value(const JointNode& n) const { return n.gained + 1e-3 * n.shape; }
  double Gain(const JointNode& n) const { return n.gained; }
};

// Brute force over every joint sequence from the root, independent of the
// engine's tree: returns the best value and whether any leaf is feasible.
template <class Model>
double BruteForce(const Model& model, int depth, int hold,
                  std::vector<std::vector<int>>* best_options,
                  double* best_gain) {
  int first = 1;
  for (int a = 0; a < model.num_agents(); ++a) first *= model.num_options(a);
  int64_t total = 1;
  for (int d = 0; d < depth; ++d) total *= first;
  double best = -std::numeric_limits<double>::infinity();
  *best_gain = -std::numeric_limits<double>::infinity();
  for (int64_t leaf = 0; leaf < total; ++leaf) {
    std::vector<std::vector<int>> opts(depth,
                                       std::vector<int>(model.num_agents()));
    int64_t rest = leaf;
    for (int d = depth - 1; d >= 0; --d) {
      int64_t c = rest % first;
      rest /= first;
      for (int a = 0; a < model.num_agents(); ++a) {
        opts[d][a] = static_cast<int>(c % model.num_options(a));
        c /= model.num_options(a);
      }
    }
    std::vector<typename Model::AgentNode> agents;
    for (int a = 0; a < model.num_agents(); ++a) {
      agents.push_back(model.RootAgent(a));
    }
    typename Model::JointNode joint = model.RootJoint(), next;
    bool ok = true;
    for (int d = 0; d < depth && ok; ++d) {
      std::vector<const typename Model::AgentNode*> children;
      std::vector<typename Model::AgentNode> kids(model.num_agents());
      for (int a = 0; a < model.num_agents() && ok; ++a) {
        ok = model.PredictAgent(a, agents[a], opts[d][a], hold, &kids[a]);
      }
      if (!ok) break;
      agents = kids;
      for (auto& k : agents) children.push_back(&k);
      model.Update(joint, children.data(), &next);
      joint = next;
    }
    if (!ok) continue;
    *best_gain = std::max(*best_gain, model.Gain(joint));
    if (model.Value(joint) > best) {
      best = model.Value(joint);
      *best_options = opts;
    }
  }
  return best;
}

TEST(EetsTest, LineModelMatchesBruteForceAndCountsEachNodeOnce) {
  LineModel model;
  model.observe_at = 2;  // reachable: something gains at hold 1
  EetsOptions options;
  options.horizon = 3;
  const EetsResult r = RunEets(model, options);
  std::vector<std::vector<int>> brute_options;
  double brute_gain;
  const double brute = BruteForce(model, 3, 1, &brute_options, &brute_gain);
  EXPECT_EQ(r.summary.stop_reason, StopReason::kSearched);
  EXPECT_DOUBLE_EQ(r.summary.best_value, brute);
  EXPECT_EQ(r.options, brute_options);
  // 2 agents x (3 + 9 + 27) agent nodes; joint tree 9 + 81 + 729 nodes.
  EXPECT_EQ(r.summary.agent_predictions, 2 * (3 + 9 + 27));
  EXPECT_EQ(r.summary.tree_nodes, 9 + 81 + 729);
  EXPECT_EQ(r.summary.leaves, 729);
  EXPECT_EQ(r.summary.predictions, 2 * 39 + 819);

  EetsOptions naive = options;
  naive.share_prefixes = false;
  const EetsResult n = RunEets(model, naive);
  EXPECT_DOUBLE_EQ(n.summary.best_value, brute);
  EXPECT_EQ(n.options, brute_options);
  EXPECT_EQ(n.summary.tree_nodes, 729 * 3);  // every leaf from the root
}

TEST(EetsTest, ThreadsGiveTheSameAnswer) {
  LineModel model;
  model.agents = 2;
  model.options = 5;
  model.observe_at = 3;
  model.start = {0, 1};
  EetsOptions one;
  one.horizon = 3;
  one.num_threads = 1;
  EetsOptions two = one;
  two.num_threads = 2;
  two.min_leaves_per_thread = 1;
  const EetsResult a = RunEets(model, one);
  const EetsResult b = RunEets(model, two);
  EXPECT_EQ(a.summary.threads_used, 1);
  EXPECT_EQ(b.summary.threads_used, 2);
  EXPECT_EQ(a.options, b.options);
  EXPECT_EQ(a.summary.best_value, b.summary.best_value);
  EXPECT_EQ(a.summary.tree_nodes, b.summary.tree_nodes);
}

TEST(EetsTest, PruningNeverReturnsAnInfeasibleSequence) {
  LineModel model;
  model.agents = 1;
  model.options = 3;
  model.limit = 1;       // |position| <= 1
  model.observe_at = 1;  // gains at +1
  model.start = {1};     // moving right is infeasible at once
  EetsOptions options;
  options.horizon = 3;
  const EetsResult r = RunEets(model, options);
  EXPECT_GT(r.summary.pruned, 0);
  std::vector<std::vector<int>> brute_options;
  double gain;
  const double brute = BruteForce(model, 3, 1, &brute_options, &gain);
  EXPECT_DOUBLE_EQ(r.summary.best_value, brute);
  LineModel::AgentNode node = model.RootAgent(0), next;
  for (const auto& step : r.options) {
    ASSERT_TRUE(model.PredictAgent(0, node, step[0], 1, &next));
    node = next;
  }
}

TEST(EetsTest, NoFeasibleControlIsReported) {
  LineModel model;
  model.agents = 1;
  model.options = 1;  // can only move by 0 ... make it infeasible:
  model.limit = -1;   // every position is infeasible
  EetsOptions options;
  options.horizon = 2;
  const EetsResult r = RunEets(model, options);
  EXPECT_EQ(r.summary.stop_reason, StopReason::kNoFeasibleControl);
  EXPECT_EQ(r.summary.leaves, 0);
  EXPECT_EQ(r.options.size(), 2u);
}

TEST(EetsTest, HorizonDoublesExactlyWhenNoBranchGains) {
  EetsOptions options;
  options.horizon = 2;
  options.max_doublings = 1;
  LineModel model;
  model.agents = 1;
  model.start = {0};
  // Reach at hold 1 is 2 steps: observe_at = 2 gains -> no doubling.
  model.observe_at = 2;
  EXPECT_EQ(RunEets(model, options).summary.stop_reason, StopReason::kSearched);
  EXPECT_EQ(RunEets(model, options).summary.attempts, 1);
  // observe_at = 3 needs 3 unit steps: only the doubled horizon (4) gains.
  model.observe_at = 3;
  const EetsResult doubled = RunEets(model, options);
  EXPECT_EQ(doubled.summary.stop_reason, StopReason::kHorizonDoubled);
  EXPECT_EQ(doubled.summary.hold_steps, 2);
  EXPECT_EQ(doubled.summary.attempts, 2);
  std::vector<std::vector<int>> brute_options;
  double gain;
  const double brute = BruteForce(model, 2, 2, &brute_options, &gain);
  EXPECT_DOUBLE_EQ(doubled.summary.best_value, brute);
  EXPECT_EQ(doubled.options, brute_options);
  EXPECT_EQ(doubled.options[0][0], 2);  // move right
  // observe_at = 5 is out of reach even doubled: random feasible control.
  model.observe_at = 5;
  model.limit = 3;
  model.start = {-3};  // moving left is infeasible
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    options.seed = seed;
    const EetsResult random = RunEets(model, options);
    EXPECT_EQ(random.summary.stop_reason, StopReason::kRandomFeasible);
    EXPECT_NE(random.options[0][0], 0) << "seed " << seed;
    // The whole returned sequence is feasible, not just its first control.
    LineModel::AgentNode node = model.RootAgent(0), next;
    for (const auto& step : random.options) {
      ASSERT_TRUE(model.PredictAgent(0, node, step[0], 1, &next));
      node = next;
    }
  }
}

// ---- The bearing-only target model against brute force. ----

BearingTargetModel RandomTargetModel(int robots, int targets, int options,
                                     uint64_t seed, double nogo_radius) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  BearingRobotSpec spec;
  spec.num_options = options;
  std::vector<BearingRobotSpec> specs(robots, spec);
  std::vector<Eigen::Vector3d> poses;
  for (int a = 0; a < robots; ++a) {
    poses.emplace_back(u(rng), u(rng), angle(rng));
  }
  std::vector<Eigen::Vector2d> means;
  std::vector<Eigen::Matrix2d> info;
  std::vector<NoGoZone> zones;
  for (int j = 0; j < targets; ++j) {
    means.emplace_back(u(rng), u(rng));
    Eigen::Matrix2d m;
    const double t = angle(rng);
    const Eigen::Matrix2d R = Rotation2(t);
    m = R * Eigen::Vector2d(0.05, 0.6).asDiagonal() * R.transpose();
    info.push_back(m);
    zones.push_back(NoGoZone{means.back(), nogo_radius});
  }
  return BearingTargetModel(specs, poses, means, info, zones,
                            ObjectiveKind::kMinEigenvalue);
}

// The size limits, computed without overflow for any number of agents.
TEST(EetsTest, SearchesBeyondTheLimitsAreRefusedWithTheReason) {
  std::string error;
  // 5^7 = 78 125 leaves of 40-byte nodes, as the ch4 MPC(7) runs.
  EXPECT_TRUE(EetsSizeFits(7, {5}, 40.0, &error)) << error;
  // Agent tree: 1 + 64 + ... + 64^5 = 1.09e9 nodes.
  EXPECT_FALSE(EetsSizeFits(5, {64}, 40.0, &error));
  EXPECT_NE(error.find("the tree of 64 options to 5 levels has 1.09e+09 "
                       "nodes"),
            std::string::npos)
      << error;
  // Joint first level: 3^100 controls per step.
  EXPECT_FALSE(EetsSizeFits(1, std::vector<int>(100, 3), 40.0, &error));
  EXPECT_NE(error.find("100 agents planned jointly have 5.15e+47 joint "
                       "controls per step"),
            std::string::npos)
      << error;
  // Joint leaves: 2^32 exactly fits, one level more does not.
  EXPECT_TRUE(EetsSizeFits(4, {16, 16}, 40.0, &error)) << error;
  EXPECT_FALSE(EetsSizeFits(4, {16, 1 << 20}, 40.0, &error));
  EXPECT_NE(error.find("agent 1's tree of 1048576 options"), std::string::npos)
      << error;
  EXPECT_FALSE(EetsSizeFits(5, {16, 16}, 40.0, &error));
  EXPECT_NE(error.find("256 joint controls per step over 5 levels make "
                       "1.1e+12 leaves"),
            std::string::npos)
      << error;
  // Through the model: its own option counts and node size.
  LineModel model;
  model.agents = 2;
  model.options = 5;
  EXPECT_TRUE(EetsSearchFits(model, 6, &error)) << error;
  EXPECT_FALSE(EetsSearchFits(model, 7, &error));  // 25^7 = 6.1e9 leaves
}

TEST(EetsTest, TargetModelMatchesBruteForce) {
  int searched = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const int robots = seed % 2 == 0 ? 2 : 1;
    const int depth = robots == 2 ? 2 : 3;
    const BearingTargetModel model =
        RandomTargetModel(robots, 2, robots == 2 ? 3 : 5, seed, 4.0);
    EetsOptions options;
    options.horizon = depth;
    options.max_doublings = 0;
    const EetsResult r = RunEets(model, options);
    std::vector<std::vector<int>> brute_options;
    double gain;
    const double brute = BruteForce(model, depth, 1, &brute_options, &gain);
    if (r.summary.leaves == 0) continue;
    if (!(gain > 0.0)) {
      EXPECT_EQ(r.summary.stop_reason, StopReason::kRandomFeasible);
      continue;
    }
    ++searched;
    EXPECT_EQ(r.summary.stop_reason, StopReason::kSearched);
    EXPECT_DOUBLE_EQ(r.summary.best_value, brute) << "seed " << seed;
    BearingTargetModel::JointNode end;
    ASSERT_TRUE(SimulateOptions(model, r.options, 1, &end)) << "seed " << seed;
    EXPECT_DOUBLE_EQ(model.Value(end), brute);
  }
  EXPECT_GE(searched, 6);
}

TEST(EetsTest, TargetModelPrunesNoGoZones) {
  // A robot heading straight at a target 5.5 m away with a 2.5 m zone: going
  // straight or turning at half rate enters the zone within 3 steps at 2 m/s
  // (turn radius 7.6 m passes 1.8 m from the target); hard turns (radius
  // 3.8 m) pass 2.9 m from it.
  BearingRobotSpec spec;
  spec.num_options = 5;
  const BearingTargetModel model(
      {spec}, {Eigen::Vector3d(0, 0, 0)}, {Eigen::Vector2d(5.5, 0.0)},
      {Eigen::Matrix2d::Identity()}, {NoGoZone{Eigen::Vector2d(5.5, 0.0), 2.5}},
      ObjectiveKind::kMinEigenvalue);
  EetsOptions options;
  options.horizon = 3;
  const EetsResult r = RunEets(model, options);
  EXPECT_GT(r.summary.pruned, 0);
  ASSERT_NE(r.summary.stop_reason, StopReason::kNoFeasibleControl);
  BearingTargetModel::JointNode end;
  EXPECT_TRUE(SimulateOptions(model, r.options, r.summary.hold_steps, &end));
  const int first = r.options[0][0];
  EXPECT_TRUE(first == 0 || first == 4) << first;  // only hard turns survive
}

}  // namespace
}  // namespace splam
