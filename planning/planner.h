// The planning plug-in's interface: a Belief and constraints in, the control
// to apply and a PlanSummary out (ARCHITECTURE rule 5). The planner never
// sees the estimator: callers copy what it needs into the Belief.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "factors/status.h"
#include "planning/eets.h"

namespace splam {

/// What the planner knows. Target localisation: robot poses are known
/// (agent_states, (x, y, theta) [m, rad] world frame) and each target is an
/// independent Gaussian block (feature_means [m], feature_information
/// [1/m^2]). Active SLAM fills joint_covariance over {pose, features} too.
struct Belief {
  std::vector<Eigen::VectorXd> agent_states;
  std::vector<Eigen::VectorXd> feature_means;
  std::vector<Eigen::MatrixXd> feature_information;
  Eigen::MatrixXd joint_covariance;  ///< optional; empty when unused

  /// Finite values, matching sizes, symmetric positive-definite blocks.
  Status Validate() const;
};

/// A disc (2D) or vertical cylinder (3D) the agents must not enter.
struct NoGoZone {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
};

struct PlanningConstraints {
  std::vector<NoGoZone> no_go;
};

struct PlanResult {
  /// Per agent, the control to apply now (target planners: (v [m/s],
  /// omega [rad/s]) or (roll change [rad]) for UAVs).
  std::vector<Eigen::VectorXd> controls;
  /// [unit step][agent]: the whole planned sequence.
  std::vector<std::vector<Eigen::VectorXd>> sequence;
  PlanSummary summary;
};

class Planner {
 public:
  virtual ~Planner() = default;
  virtual std::string name() const = 0;
  /// Bad input (invalid belief, wrong agent count) is an error; the result
  /// is untouched then.
  virtual Status Plan(const Belief& belief,
                      const PlanningConstraints& constraints,
                      PlanResult* result) = 0;
};

/// Planners by name. `Setup` is what a family of planners is built from
/// (the target problem's robots and options; the active-SLAM problem's).
template <class Setup>
class PlannerRegistry {
 public:
  using Factory = std::function<std::unique_ptr<Planner>(const Setup&)>;

  void Register(const std::string& name, Factory factory) {
    factories_[name] = std::move(factory);
  }
  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    for (const auto& [name, factory] : factories_) names.push_back(name);
    return names;
  }
  /// Error naming the known planners when `name` is unknown.
  Status Create(const std::string& name, const Setup& setup,
                std::unique_ptr<Planner>* planner) const {
    const auto it = factories_.find(name);
    if (it == factories_.end()) {
      std::string known;
      for (const std::string& n : Names())
        known += (known.empty() ? "" : ", ") + n;
      return Status::Error("unknown planner '" + name + "' (known: " + known +
                           ")");
    }
    *planner = it->second(setup);
    return Status::Ok();
  }

 private:
  std::map<std::string, Factory> factories_;
};

}  // namespace splam
