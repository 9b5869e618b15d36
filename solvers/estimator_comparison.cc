#include "solvers/estimator_comparison.h"

#include <malloc.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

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

// Peak memory of one estimator: the process' resident set when it starts
// (after returning freed heap to the kernel), then the high-water mark VmHWM,
// reset by writing "5" to /proc/self/clear_refs (Linux >= 4.0).
struct MemoryMark {
  double start_mb = 0.0;
  bool reset = false;
};

double StatusFieldMb(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0)
      return std::atof(line.c_str() + key.size()) / 1024.0;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

MemoryMark StartMemoryMark() {
  MemoryMark mark;
  malloc_trim(0);
  mark.start_mb = StatusFieldMb("VmRSS:");
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.flush();
  mark.reset = clear.good() && std::isfinite(mark.start_mb);
  return mark;
}

double PeakMemoryAboveMb(const MemoryMark& mark) {
  if (!mark.reset) return std::numeric_limits<double>::quiet_NaN();
  return std::max(0.0, StatusFieldMb("VmHWM:") - mark.start_mb);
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
  LandmarkId first_new_id = 0;
  for (const LandmarkVertex& l : graph.landmarks) {
    first_new_id = std::max(first_new_id, l.id + 1);
  }
  for (const Edge& e : graph.edges) {
    if (IsLandmarkEdge(e.kind))
      first_new_id = std::max(first_new_id, e.other + 1);
  }
  SmootherAssociator associator(options.smoother_association, first_new_id);
  if (options.smoother_nn_association) {
    run.associate = [&](PoseId pose, Smoother* s, std::vector<Edge>* edges) {
      return associator.Associate(pose, s, edges);
    };
  }
  RunSummary summary;
  Status s = RunIncremental(graph, run, &smoother, &summary);
  trace->association = associator.stats();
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
      !options.marginalised.IsValid(&error) ||
      !options.smoother_association.IsValid(&error)) {
    return Status::Error(error);
  }
  std::vector<EstimatorTrace> out;
  auto measured = [&](const std::function<Status(EstimatorTrace*)>& run) {
    out.emplace_back();
    const MemoryMark mark = StartMemoryMark();
    Status s = run(&out.back());
    out.back().peak_memory_mb = PeakMemoryAboveMb(mark);
    return s;
  };
  if (options.run_ekf) {
    Status s = measured([&](EstimatorTrace* t) {
      return RunEkfTrace(graph, controls_per_pose, options, t);
    });
    if (!s.ok()) return s;
  }
  if (options.run_smoother) {
    Status s = measured([&](EstimatorTrace* t) {
      return RunSmootherTrace(graph, options, false, t);
    });
    if (!s.ok()) return s;
  }
  if (options.run_smoother_marg) {
    Status s = measured([&](EstimatorTrace* t) {
      return RunSmootherTrace(graph, options, true, t);
    });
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
