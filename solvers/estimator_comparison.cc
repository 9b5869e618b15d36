#include "solvers/estimator_comparison.h"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <limits>

#include "factors/angle.h"
#include "factors/chi_square.h"
#include "solvers/ekf_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace {

const Eigen::Matrix3d kNanCovariance =
    Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());

Status RunEkfTrace(
    const Graph& graph,
    const std::vector<std::vector<UnicycleControl>>* controls_per_pose,
    const ComparisonOptions& options, EstimatorTrace* trace) {
  std::vector<EkfStep> steps;
  Status s = GraphToEkfSteps(graph, controls_per_pose, &steps);
  if (!s.ok()) return s;
  trace->name = "ekf";
  Ekf ekf(options.ekf);
  EkfRunSummary summary;
  const int n = static_cast<int>(steps.size());
  s = RunEkf(steps, graph.poses[0].initial, Eigen::Matrix3d::Zero(), &ekf,
             &summary, [&](int k, const Ekf& f) {
               trace->pose.push_back(f.Pose());
               if (options.pose_covariances) {
                 trace->covariance.push_back(f.PoseCovariance());
               }
               trace->state_dim.push_back(f.StateDim());
               if (options.progress) options.progress("ekf", k, n);
             });
  if (!s.ok()) return Status::Error(graph.source + ": " + s.message());
  trace->step_ms = summary.step_ms;
  trace->seconds = summary.seconds;
  trace->final_estimate.poses[graph.poses.back().id] = ekf.Pose();
  for (LandmarkId id : ekf.FeatureIds()) {
    trace->final_estimate.landmarks[id] = ekf.Feature(id);
    trace->landmark_covariances[id] = ekf.FeatureCovariance(id);
  }
  return Status::Ok();
}

Status RunSmootherTrace(const Graph& graph, const ComparisonOptions& options,
                        bool marginalised, EstimatorTrace* trace) {
  trace->name = marginalised ? "smoother_marg" : "smoother";
  RunOptions run;
  run.smoother = options.smoother;
  run.final_full_solve = !marginalised && options.final_full_solve;
  if (marginalised) run.marginalization = options.marginalised;
  Smoother smoother(run.smoother);
  run.progress = [&](int k, int n, const UpdateSummary&) {
    const PoseId id = graph.poses[k].id;
    trace->pose.push_back(smoother.Pose(id));
    trace->state_dim.push_back(smoother.num_active_poses());
    if (options.pose_covariances) {
      Eigen::MatrixXd cov;
      if (k > 0 && smoother.MarginalCovariance({id}, {}, &cov).ok()) {
        trace->covariance.push_back(cov);
      } else {
        if (k > 0) ++trace->covariance_failures;
        trace->covariance.push_back(k == 0 ? Eigen::Matrix3d::Zero()
                                           : kNanCovariance);
      }
    }
    if (options.progress) options.progress(trace->name, k, n);
  };
  RunSummary summary;
  Status s = RunIncremental(graph, run, &smoother, &summary);
  if (!s.ok()) return Status::Error(trace->name + ": " + s.message());
  trace->step_ms = summary.step_ms;
  trace->seconds = summary.seconds;
  trace->marginalised_landmarks = summary.marginalised_landmarks;
  trace->restarted_landmarks = summary.restarted_landmarks;
  trace->final_estimate = smoother.GetEstimate();
  return Status::Ok();
}

}  // namespace

Status RunComparison(
    const Graph& graph,
    const std::vector<std::vector<UnicycleControl>>* controls_per_pose,
    const ComparisonOptions& options, std::vector<EstimatorTrace>* traces) {
  if (graph.poses.empty() || !graph.poses[0].has_initial) {
    return Status::Error(graph.source +
                         ": the first pose needs an initial value (the start "
                         "pose every estimator shares)");
  }
  std::string error;
  if (!options.ekf.IsValid(&error) || !options.smoother.IsValid(&error) ||
      !options.marginalised.IsValid(&error)) {
    return Status::Error(error);
  }
  std::vector<EstimatorTrace> out;
  if (options.run_ekf) {
    out.emplace_back();
    Status s = RunEkfTrace(graph, controls_per_pose, options, &out.back());
    if (!s.ok()) return s;
  }
  if (options.run_smoother) {
    out.emplace_back();
    Status s = RunSmootherTrace(graph, options, false, &out.back());
    if (!s.ok()) return s;
  }
  if (options.run_smoother_marg) {
    out.emplace_back();
    Status s = RunSmootherTrace(graph, options, true, &out.back());
    if (!s.ok()) return s;
  }
  *traces = std::move(out);
  return Status::Ok();
}

double PoseNees(const Eigen::Vector3d& estimate, const Eigen::Matrix3d& P,
                const Eigen::Vector3d& reference) {
  Eigen::Vector3d e = estimate - reference;
  e(2) = WrapAngle(e(2));
  Eigen::LLT<Eigen::Matrix3d> llt(P);
  if (!P.allFinite() || llt.info() != Eigen::Success) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return e.dot(llt.solve(e));
}

void NeesBounds(int dof, int runs, double* low, double* high) {
  const double n = runs;
  *low = ChiSquareQuantile(0.025, dof * n) / n;
  *high = ChiSquareQuantile(0.975, dof * n) / n;
}

}  // namespace splam
