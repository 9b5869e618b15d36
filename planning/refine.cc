// Continuous refinement of an EETS plan (thesis 3.7.2). The thesis used
// Matlab's SQP; here L-BFGS on a ceres::GradientProblem. Bounds
// |u| <= u_max (turn rate, or bank angle for UAVs) are kept by the
// reparameterisation u = u_max * tanh(s); the no-go constraint enters as a
// quadratic penalty on the clearance, and the min over targets as a soft-min.
// The result is accepted only if the exact (hard-min, hard-constraint)
// objective improves, so refinement never makes a plan worse or infeasible.
#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <ceres/jet.h>
#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "planning/target_planning.h"

namespace splam {
namespace {

constexpr int kMaxParameters = 16;
using Jet = ceres::Jet<double, kMaxParameters>;

class RefineCost : public ceres::FirstOrderFunction {
 public:
  RefineCost(const BearingTargetModel& model, int steps, double temperature,
             double penalty, int64_t* evaluations)
      : model_(model),
        steps_(steps),
        temperature_(temperature),
        penalty_(penalty),
        evaluations_(evaluations) {}

  int NumParameters() const override { return steps_ * model_.num_agents(); }

  bool Evaluate(const double* s, double* cost,
                double* gradient) const override {
    ++*evaluations_;
    const int n = NumParameters();
    const int agents = model_.num_agents();
    const int targets = model_.num_targets();
    const int dim = model_.target_dim();
    const int packed = PackedSize(dim);
    std::vector<Jet> info(packed * targets);
    for (int j = 0; j < targets; ++j) {
      for (int k = 0; k < packed; ++k) {
        info[packed * j + k] = Jet(model_.prior()(k, j));
      }
    }
    std::vector<Vector3<Jet>> poses(agents);
    for (int a = 0; a < agents; ++a) {
      for (int k = 0; k < 3; ++k) poses[a](k) = Jet(model_.poses()[a](k));
    }
    Jet gained(0.0), penalty(0.0);
    for (int step = 0; step < steps_; ++step) {
      for (int a = 0; a < agents; ++a) {
        const int i = step * agents + a;
        const Jet s_i(s[i], i);
        const Jet u = Jet(model_.robots()[a].MaxControl()) * tanh(s_i);
        Jet clearance(std::numeric_limits<double>::infinity());
        PredictBearingStep<Jet>(model_.robots()[a], u, model_.targets(),
                                model_.zones(), &poses[a], info.data(), &gained,
                                &clearance);
        if (clearance.a < 0.0) penalty += clearance * clearance;
      }
    }
    Jet value;
    if (model_.objective() == ObjectiveKind::kMinEigenvalue && targets > 1) {
      // Soft-min: m - tau * log(sum exp(-(l_j - m) / tau)).
      std::vector<Jet> eig(targets);
      double m = std::numeric_limits<double>::infinity();
      for (int j = 0; j < targets; ++j) {
        eig[j] = BearingTargetObjective(ObjectiveKind::kMinEigenvalue,
                                        info.data() + packed * j, 1, dim);
        m = std::min(m, eig[j].a);
      }
      Jet sum(0.0);
      for (int j = 0; j < targets; ++j) {
        sum += exp(-(eig[j] - Jet(m)) / Jet(temperature_));
      }
      value = Jet(m) - Jet(temperature_) * log(sum);
    } else {
      value =
          BearingTargetObjective(model_.objective(), info.data(), targets, dim);
    }
    const Jet total = -value + Jet(penalty_) * penalty;
    if (!std::isfinite(total.a)) return false;
    *cost = total.a;
    if (gradient != nullptr) {
      for (int i = 0; i < n; ++i) gradient[i] = total.v(i);
    }
    return true;
  }

 private:
  const BearingTargetModel& model_;
  int steps_;
  double temperature_;
  double penalty_;
  int64_t* evaluations_;  ///< Evaluate calls, counted for PlanSummary
};

}  // namespace

double RefineControls(const BearingTargetModel& model,
                      const RefineOptions& options,
                      std::vector<std::vector<double>>* controls,
                      int* iterations, int64_t* predictions) {
  if (iterations != nullptr) *iterations = 0;
  int64_t unused_predictions = 0;
  if (predictions == nullptr) predictions = &unused_predictions;
  *predictions = 0;
  BearingTargetModel::JointNode node;
  const double start_value =
      SimulateControls(model, *controls, &node, predictions)
          ? model.Value(node)
          : -std::numeric_limits<double>::infinity();
  const int steps = static_cast<int>(controls->size());
  const int agents = model.num_agents();
  if (steps * agents > kMaxParameters || steps == 0 ||
      !std::isfinite(start_value) || options.max_iterations == 0) {
    return start_value;
  }
  std::vector<double> s(steps * agents);
  for (int step = 0; step < steps; ++step) {
    for (int a = 0; a < agents; ++a) {
      const double max = model.robots()[a].MaxControl();
      const double u =
          max > 0.0 ? std::clamp((*controls)[step][a] / max, -0.98, 0.98) : 0.0;
      s[step * agents + a] = std::atanh(u);
    }
  }
  const double scale = std::max(std::abs(start_value), 1e-12);
  int64_t evaluations = 0;
  ceres::GradientProblem problem(
      new RefineCost(model, steps, options.softmin_fraction * scale,
                     options.nogo_penalty * scale, &evaluations));
  ceres::GradientProblemSolver::Options solver_options;
  solver_options.line_search_direction_type = ceres::LBFGS;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(solver_options, problem, s.data(), &summary);
  if (iterations != nullptr) {
    *iterations = static_cast<int>(summary.iterations.size());
  }
  // Each evaluation predicts every agent's every unit step.
  *predictions += evaluations * steps * agents;
  std::vector<std::vector<double>> refined(steps, std::vector<double>(agents));
  for (int step = 0; step < steps; ++step) {
    for (int a = 0; a < agents; ++a) {
      refined[step][a] =
          model.robots()[a].MaxControl() * std::tanh(s[step * agents + a]);
    }
  }
  if (!SimulateControls(model, refined, &node, predictions)) {
    return start_value;
  }
  const double value = model.Value(node);
  if (!(value > start_value)) return start_value;
  *controls = refined;
  return value;
}

}  // namespace splam
