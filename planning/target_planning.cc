#include "planning/target_planning.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>

namespace splam {

bool BearingRobotSpec::IsValid(std::string* error) const {
  auto positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  if (!std::isfinite(speed_mps) || speed_mps < 0.0) {
    *error = "speed must be finite and >= 0";
  } else if (!std::isfinite(max_turn_rate_radps) || max_turn_rate_radps < 0.0) {
    *error = "max turn rate must be finite and >= 0";
  } else if (!positive(dt_s)) {
    *error = "dt must be > 0";
  } else if (substeps < 1 || substeps > 1000) {
    *error = "substeps must be in [1, 1000]";
  } else if (!positive(fov_half_angle_rad)) {
    *error = "field of view must be > 0";
  } else if (!positive(max_range_m)) {
    *error = "range must be > 0";
  } else if (!positive(bearing_sigma_rad)) {
    *error = "bearing sigma must be > 0";
  } else if (kind == TargetRobotKind::kUav &&
             !(positive(speed_mps) && positive(altitude_m) &&
               std::isfinite(max_bank_rad) && max_bank_rad >= 0.0 &&
               max_bank_rad < kPi / 2 && std::abs(pitch_rad) < kPi / 2)) {
    *error =
        "UAV: speed and altitude must be > 0, bank in [0, pi/2), |pitch| < "
        "pi/2";
  } else if (num_options < 1 || num_options > 1024) {
    *error = "number of control options must be in [1, 1024]";
  } else {
    return true;
  }
  return false;
}

BearingTargetModel::BearingTargetModel(
    std::vector<BearingRobotSpec> robots, std::vector<Eigen::Vector3d> poses,
    const std::vector<Eigen::VectorXd>& target_means,
    const std::vector<Eigen::MatrixXd>& target_information,
    std::vector<NoGoZone> zones, ObjectiveKind objective)
    : robots_(std::move(robots)),
      poses_(std::move(poses)),
      zones_(std::move(zones)),
      objective_(objective) {
  CHECK_EQ(robots_.size(), poses_.size());
  CHECK(!robots_.empty());
  CHECK_EQ(target_means.size(), target_information.size());
  CHECK_LE(static_cast<int>(target_means.size()), kMaxTargets);
  target_dim_ = robots_.front().TargetDim();
  for (const BearingRobotSpec& r : robots_) {
    CHECK_EQ(r.TargetDim(), target_dim_);
  }
  const int n = PackedSize(target_dim_);
  prior_.resize(n, target_means.size());
  for (size_t j = 0; j < target_means.size(); ++j) {
    CHECK_EQ(target_means[j].size(), target_dim_);
    CHECK_EQ(target_information[j].rows(), target_dim_);
    CHECK_EQ(target_information[j].cols(), target_dim_);
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    t.head(target_dim_) = target_means[j];
    targets_.push_back(t);
    for (int r = 0; r < target_dim_; ++r) {
      for (int c = r; c < target_dim_; ++c) {
        prior_(PackedIndex(target_dim_, r, c), j) = target_information[j](r, c);
      }
    }
  }
}

BearingTargetModel::AgentNode BearingTargetModel::RootAgent(int agent) const {
  AgentNode node;
  node.pose = poses_[agent];
  node.info.setZero(PackedSize(target_dim_), num_targets());
  return node;
}

BearingTargetModel::JointNode BearingTargetModel::RootJoint() const {
  JointNode node;
  node.info = prior_;
  return node;
}

bool BearingTargetModel::PredictAgent(int agent, const AgentNode& parent,
                                      int option, int hold,
                                      AgentNode* child) const {
  const BearingRobotSpec& spec = robots_[agent];
  const double control = spec.Control(option);
  child->pose = parent.pose;
  child->info.setZero(PackedSize(target_dim_), num_targets());
  child->gained = 0.0;
  for (int s = 0; s < hold; ++s) {
    if (!PredictBearingStep<double>(spec, control, targets_, zones_,
                                    &child->pose, child->info.data(),
                                    &child->gained)) {
      return false;
    }
  }
  return true;
}

void BearingTargetModel::Update(const JointNode& parent,
                                const AgentNode* const* children,
                                JointNode* child) const {
  child->info = parent.info;
  child->gained = parent.gained;
  for (int a = 0; a < num_agents(); ++a) {
    child->info += children[a]->info;
    child->gained += children[a]->gained;
  }
}

bool SimulateOptions(const BearingTargetModel& model,
                     const std::vector<std::vector<int>>& options, int hold,
                     BearingTargetModel::JointNode* final_node) {
  std::vector<BearingTargetModel::AgentNode> agents(model.num_agents());
  std::vector<const BearingTargetModel::AgentNode*> children(
      model.num_agents());
  for (int a = 0; a < model.num_agents(); ++a) agents[a] = model.RootAgent(a);
  BearingTargetModel::JointNode joint = model.RootJoint(), next;
  for (const std::vector<int>& step : options) {
    CHECK_EQ(static_cast<int>(step.size()), model.num_agents());
    for (int a = 0; a < model.num_agents(); ++a) {
      BearingTargetModel::AgentNode child;
      if (!model.PredictAgent(a, agents[a], step[a], hold, &child)) {
        return false;
      }
      agents[a] = child;
      children[a] = &agents[a];
    }
    model.Update(joint, children.data(), &next);
    joint = next;
  }
  *final_node = joint;
  return true;
}

bool SimulateControls(const BearingTargetModel& model,
                      const std::vector<std::vector<double>>& controls,
                      BearingTargetModel::JointNode* final_node,
                      int64_t* predictions) {
  BearingTargetModel::JointNode joint = model.RootJoint();
  std::vector<Eigen::Vector3d> poses = model.poses();
  for (const std::vector<double>& step : controls) {
    CHECK_EQ(static_cast<int>(step.size()), model.num_agents());
    for (int a = 0; a < model.num_agents(); ++a) {
      const BearingRobotSpec& spec = model.robots()[a];
      const double u =
          std::clamp(step[a], -spec.MaxControl(), spec.MaxControl());
      if (predictions != nullptr) ++*predictions;
      if (!PredictBearingStep<double>(spec, u, model.targets(), model.zones(),
                                      &poses[a], joint.info.data(),
                                      &joint.gained)) {
        return false;
      }
    }
  }
  *final_node = joint;
  return true;
}

bool TargetPlanningSetup::IsValid(std::string* error) const {
  if (robots.empty()) {
    *error = "no robots";
    return false;
  }
  for (size_t i = 0; i < robots.size(); ++i) {
    if (!robots[i].IsValid(error)) {
      *error = "robot " + std::to_string(i) + ": " + *error;
      return false;
    }
  }
  if (!eets.IsValid(error)) return false;
  // Each robot's own tree; the joint search is checked where it is planned
  // (the decentralised planner never searches it).
  for (size_t i = 0; i < robots.size(); ++i) {
    if (!EetsSizeFits(eets.horizon, {robots[i].num_options},
                      sizeof(BearingTargetModel::AgentNode) + 1.0, error)) {
      *error = "robot " + std::to_string(i) + ": " + *error;
      return false;
    }
  }
  if (refine.max_iterations < 0 || !(refine.softmin_fraction > 0.0) ||
      !(refine.nogo_penalty >= 0.0)) {
    *error = "refine options out of range";
    return false;
  }
  return true;
}

Status MakeBearingTargetModel(const TargetPlanningSetup& setup,
                              const Belief& belief,
                              const PlanningConstraints& constraints,
                              const std::vector<int>& agents,
                              std::unique_ptr<BearingTargetModel>* model) {
  const Status valid = belief.Validate();
  if (!valid.ok()) return valid;
  if (belief.agent_states.size() != setup.robots.size()) {
    return Status::Error("belief has " +
                         std::to_string(belief.agent_states.size()) +
                         " robot poses, the planner " +
                         std::to_string(setup.robots.size()) + " robots");
  }
  if (static_cast<int>(belief.feature_means.size()) >
      BearingTargetModel::kMaxTargets) {
    return Status::Error("at most " +
                         std::to_string(BearingTargetModel::kMaxTargets) +
                         " targets");
  }
  for (const NoGoZone& zone : constraints.no_go) {
    if (!zone.center_m.allFinite() || !std::isfinite(zone.radius_m) ||
        zone.radius_m < 0.0) {
      return Status::Error("no-go zone is not finite with radius >= 0");
    }
  }
  std::vector<BearingRobotSpec> robots;
  std::vector<Eigen::Vector3d> poses;
  for (size_t a = 0; a < setup.robots.size(); ++a) {
    if (!agents.empty() && std::find(agents.begin(), agents.end(),
                                     static_cast<int>(a)) == agents.end()) {
      continue;
    }
    if (belief.agent_states[a].size() != 3) {
      return Status::Error("robot " + std::to_string(a) +
                           ": pose must be (x, y, theta)");
    }
    robots.push_back(setup.robots[a]);
    poses.push_back(belief.agent_states[a]);
  }
  const int dim = setup.robots.front().TargetDim();
  for (size_t a = 1; a < setup.robots.size(); ++a) {
    if (setup.robots[a].TargetDim() != dim) {
      return Status::Error("robots 0 and " + std::to_string(a) +
                           " see targets of different dimensions");
    }
  }
  for (size_t j = 0; j < belief.feature_means.size(); ++j) {
    if (belief.feature_means[j].size() != dim) {
      return Status::Error("target " + std::to_string(j) + ": mean must be " +
                           (dim == 2 ? "2D (x, y)" : "3D (x, y, z)"));
    }
  }
  *model = std::make_unique<BearingTargetModel>(
      std::move(robots), std::move(poses), belief.feature_means,
      belief.feature_information, constraints.no_go, setup.objective);
  return Status::Ok();
}

namespace {

// Fills controls and the unit-step sequence from per-agent controls (turn
// rates or bank angles): (v, u) per agent.
void FillResult(const std::vector<std::vector<double>>& sequence,
                const std::vector<BearingRobotSpec>& robots,
                PlanResult* result) {
  result->sequence.clear();
  for (const std::vector<double>& step : sequence) {
    std::vector<Eigen::VectorXd> controls;
    for (size_t a = 0; a < step.size(); ++a) {
      controls.push_back(Eigen::Vector2d(robots[a].speed_mps, step[a]));
    }
    result->sequence.push_back(controls);
  }
  result->controls = result->sequence.front();
}

std::vector<std::vector<double>> ToControls(
    const BearingTargetModel& model, const std::vector<std::vector<int>>& opts,
    int hold) {
  std::vector<std::vector<double>> rates;
  for (const std::vector<int>& step : opts) {
    std::vector<double> r;
    for (int a = 0; a < model.num_agents(); ++a) {
      r.push_back(model.robots()[a].Control(step[a]));
    }
    for (int h = 0; h < hold; ++h) rates.push_back(r);
  }
  return rates;
}

// The fallback when every branch is pruned (StopReason::kNoFeasibleControl:
// a zone moved onto a robot, or a UAV's loiter circles are blocked): each
// robot on its own takes the `horizon`-step sequence of its options (hold 1)
// whose worst margin is largest, the margin being min over sub-steps and
// zones of (distance - radius) and, for UAVs, the loiter clearance at the end
// of each step; ties go to the larger margin at the end. It leaves the zones
// as fast as the turn rate allows instead of holding option 0 (which for a
// UAV is a full bank that may circle inside a zone).
std::vector<std::vector<int>> EscapeOptions(const BearingTargetModel& model,
                                            int horizon) {
  std::vector<std::vector<int>> best(horizon,
                                     std::vector<int>(model.num_agents(), 0));
  BearingTargetModel::Info scratch;
  scratch.setZero(PackedSize(model.target_dim()), model.num_targets());
  for (int a = 0; a < model.num_agents(); ++a) {
    const BearingRobotSpec& spec = model.robots()[a];
    const bool loiter = spec.kind == TargetRobotKind::kUav &&
                        spec.require_loiter_circle && !model.zones().empty();
    int64_t sequences = 1;
    for (int d = 0; d < horizon; ++d) sequences *= spec.num_options;
    double best_worst = -std::numeric_limits<double>::infinity();
    double best_end = -std::numeric_limits<double>::infinity();
    for (int64_t code = 0; code < sequences; ++code) {
      Eigen::Vector3d pose = model.poses()[a];
      double worst = std::numeric_limits<double>::infinity();
      double end = worst;
      int64_t c = code;
      for (int d = 0; d < horizon; ++d, c /= spec.num_options) {
        const int option = static_cast<int>(c % spec.num_options);
        double clearance = std::numeric_limits<double>::infinity();
        double gained = 0.0;
        PredictBearingStep<double>(spec, spec.Control(option), model.targets(),
                                   model.zones(), &pose, scratch.data(),
                                   &gained, &clearance);
        end = clearance;
        if (loiter) {
          end = std::min(end, LoiterClearance(spec, pose, model.zones()));
        }
        worst = std::min(worst, end);
      }
      if (worst > best_worst || (worst == best_worst && end > best_end)) {
        best_worst = worst;
        best_end = end;
        int64_t digits = code;
        for (int d = 0; d < horizon; ++d, digits /= spec.num_options) {
          best[d][a] = static_cast<int>(digits % spec.num_options);
        }
      }
    }
  }
  return best;
}

class EetsTargetPlanner : public Planner {
 public:
  EetsTargetPlanner(TargetPlanningSetup setup, bool refine)
      : setup_(std::move(setup)), refine_(refine) {
    std::string error;
    CHECK(setup_.IsValid(&error)) << error;
  }
  std::string name() const override { return refine_ ? "eets+refine" : "eets"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override {
    std::unique_ptr<BearingTargetModel> model;
    const Status made =
        MakeBearingTargetModel(setup_, belief, constraints, {}, &model);
    if (!made.ok()) return made;
    std::string error;
    if (!EetsSearchFits(*model, setup_.eets.horizon, &error)) {
      return Status::Error(name() + ": " + error);
    }
    EetsOptions options = setup_.eets;
    options.seed = setup_.eets.seed + calls_++;
    EetsResult eets = RunEets(*model, options);
    if (eets.summary.stop_reason == StopReason::kNoFeasibleControl) {
      eets.options = EscapeOptions(*model, options.horizon);
    }
    std::vector<std::vector<double>> rates =
        ToControls(*model, eets.options, eets.summary.hold_steps);
    result->summary = eets.summary;
    result->summary.eets_value = eets.summary.best_value;
    if (refine_ && eets.summary.stop_reason == StopReason::kSearched) {
      const auto start = std::chrono::steady_clock::now();
      int64_t predictions = 0;
      const double refined =
          RefineControls(*model, setup_.refine, &rates, nullptr, &predictions);
      result->summary.refine_predictions = predictions;
      result->summary.agent_predictions += predictions;
      result->summary.predictions += predictions;
      result->summary.refined = refined > eets.summary.best_value;
      result->summary.best_value = refined;
      result->summary.plan_ms += std::chrono::duration<double, std::milli>(
                                     std::chrono::steady_clock::now() - start)
                                     .count();
    }
    FillResult(rates, model->robots(), result);
    return Status::Ok();
  }

 private:
  TargetPlanningSetup setup_;
  bool refine_;
  int64_t calls_ = 0;
};

// Thesis 3.7.3: each robot plans alone, ignoring what the others will see.
class DecentralisedTargetPlanner : public Planner {
 public:
  explicit DecentralisedTargetPlanner(TargetPlanningSetup setup)
      : setup_(std::move(setup)) {
    std::string error;
    CHECK(setup_.IsValid(&error)) << error;
  }
  std::string name() const override { return "decentralised"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override {
    std::unique_ptr<BearingTargetModel> joint;
    const Status made =
        MakeBearingTargetModel(setup_, belief, constraints, {}, &joint);
    if (!made.ok()) return made;
    PlanSummary summary;
    summary.stop_reason = StopReason::kSearched;
    std::vector<std::vector<double>> rates;
    const int agents = joint->num_agents();
    for (int a = 0; a < agents; ++a) {
      std::unique_ptr<BearingTargetModel> own;
      const Status m =
          MakeBearingTargetModel(setup_, belief, constraints, {a}, &own);
      if (!m.ok()) return m;
      EetsOptions options = setup_.eets;
      options.seed = setup_.eets.seed + calls_ * agents + a;
      EetsResult r = RunEets(*own, options);
      if (r.summary.stop_reason == StopReason::kNoFeasibleControl) {
        r.options = EscapeOptions(*own, options.horizon);
      }
      const std::vector<std::vector<double>> own_rates =
          ToControls(*own, r.options, r.summary.hold_steps);
      // Plans of different lengths (one robot doubled its horizon) are
      // compared over the common prefix, which is feasible for both.
      if (a == 0) {
        rates.assign(own_rates.size(), std::vector<double>(agents, 0.0));
      } else if (own_rates.size() < rates.size()) {
        rates.resize(own_rates.size());
      }
      for (size_t s = 0; s < rates.size(); ++s) rates[s][a] = own_rates[s][0];
      summary.tree_nodes += r.summary.tree_nodes;
      summary.agent_predictions += r.summary.agent_predictions;
      summary.predictions += r.summary.predictions;
      summary.leaves += r.summary.leaves;
      summary.pruned += r.summary.pruned;
      summary.plan_ms += r.summary.plan_ms;
      summary.attempts = std::max(summary.attempts, r.summary.attempts);
      if (static_cast<int>(r.summary.stop_reason) >
          static_cast<int>(summary.stop_reason)) {
        summary.stop_reason = r.summary.stop_reason;
      }
    }
    ++calls_;
    summary.root_value = joint->Value(joint->RootJoint());
    BearingTargetModel::JointNode end;
    // As RunEets: without a feasible plan (or gain) the value is the root's.
    summary.best_value =
        summary.stop_reason != StopReason::kNoFeasibleControl &&
                SimulateControls(*joint, rates, &end)
            ? joint->Value(end)
            : summary.root_value;
    summary.best_gain = end.gained;
    result->summary = summary;
    FillResult(rates, joint->robots(), result);
    return Status::Ok();
  }

 private:
  TargetPlanningSetup setup_;
  int64_t calls_ = 0;
};

// A constant control for every robot (the thesis' fixed-path baseline).
class FixedTargetPlanner : public Planner {
 public:
  explicit FixedTargetPlanner(TargetPlanningSetup setup)
      : setup_(std::move(setup)) {}
  std::string name() const override { return "fixed"; }
  Status Plan(const Belief& belief, const PlanningConstraints& constraints,
              PlanResult* result) override {
    std::unique_ptr<BearingTargetModel> model;
    const Status made =
        MakeBearingTargetModel(setup_, belief, constraints, {}, &model);
    if (!made.ok()) return made;
    std::vector<double> step;
    for (const BearingRobotSpec& r : setup_.robots) {
      const int k = setup_.fixed_option < 0
                        ? r.num_options - 1
                        : std::min(setup_.fixed_option, r.num_options - 1);
      step.push_back(r.Control(k));
    }
    const std::vector<std::vector<double>> rates(setup_.eets.horizon, step);
    PlanSummary summary;
    summary.root_value = model->Value(model->RootJoint());
    BearingTargetModel::JointNode end;
    summary.best_value = SimulateControls(*model, rates, &end)
                             ? model->Value(end)
                             : -std::numeric_limits<double>::infinity();
    result->summary = summary;
    FillResult(rates, model->robots(), result);
    return Status::Ok();
  }

 private:
  TargetPlanningSetup setup_;
};

}  // namespace

const PlannerRegistry<TargetPlanningSetup>& TargetPlanners() {
  static const PlannerRegistry<TargetPlanningSetup> registry = [] {
    PlannerRegistry<TargetPlanningSetup> registry;
    auto* r = &registry;
    r->Register("eets", [](const TargetPlanningSetup& s) {
      return std::make_unique<EetsTargetPlanner>(s, false);
    });
    r->Register("eets+refine", [](const TargetPlanningSetup& s) {
      return std::make_unique<EetsTargetPlanner>(s, true);
    });
    r->Register("decentralised", [](const TargetPlanningSetup& s) {
      return std::make_unique<DecentralisedTargetPlanner>(s);
    });
    r->Register("fixed", [](const TargetPlanningSetup& s) {
      return std::make_unique<FixedTargetPlanner>(s);
    });
    return registry;
  }();
  return registry;
}

}  // namespace splam
