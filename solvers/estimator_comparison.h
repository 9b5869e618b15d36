// Runs EKF-SLAM, full smoothing and marginalised (fixed-lag) smoothing on the
// same sequential input and records, per step, each estimator's ONLINE
// estimate of the newest pose (what a robot would act on), optionally its
// covariance, and the step's wall time. The harness behind `splam compare`;
// metrics (NEES, RMSE) are computed from these traces by the helpers below.
//
// Input: a Graph in time order whose pose 0 has an initial value (the start
// pose, shared by all estimators so that estimate and ground truth share a
// frame), odometry edges between consecutive poses and landmark edges with
// known association (the landmark ids). Optionally the raw controls per pose
// (simulation): the EKF then predicts at every control step (thesis eq.
// 5.23-5.26) and the smoothers use the graph's odometry edges, which
// integrate the same controls (eq. 5.40).
//
// Covariances of the smoothers come from Smoother::MarginalCovariance of the
// newest pose after every step (not counted in step_ms: the EKF's covariance
// is part of its step, the smoothers' is not; say so when quoting times).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"
#include "solvers/ekf.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother_association.h"

namespace splam {

struct ComparisonOptions {
  EkfOptions ekf;
  /// Shared smoother settings (window, tolerances).
  SmootherOptions smoother;
  /// The marginalised smoother's policy (the full smoother keeps everything).
  MarginalizationOptions marginalised{MarginalizationPolicy::kFixedLag, 50};
  /// Record the newest pose's covariance every step (needed for NEES).
  bool pose_covariances = true;
  /// Full smoother: solve everything once more at the end; its final
  /// estimate is then the batch optimum (the reference on real data).
  bool final_full_solve = false;
  bool run_ekf = true;
  bool run_smoother = true;
  bool run_smoother_marg = true;
  /// Smoothers: nearest-neighbour association against their own map
  /// (solvers/smoother_association.h, the EKF's gate and exclusive rule)
  /// instead of the graph's landmark ids.
  bool smoother_nn_association = false;
  SmootherAssociationOptions smoother_association;
  /// Called after every step of every estimator (name, step, steps).
  std::function<void(const std::string&, int, int)> progress;
};

struct EstimatorTrace {
  std::string name;                   ///< "ekf", "smoother", "smoother_marg".
  std::vector<Eigen::Vector3d> pose;  ///< online estimate after step k.
  std::vector<Eigen::Matrix3d> covariance;  ///< its covariance (may be empty;
                                            ///< NaN where unavailable).
  std::vector<double> step_ms;
  std::vector<int> state_dim;  ///< EKF: state size; smoothers: active poses.
  Estimate final_estimate;     ///< at the end (EKF: last pose + features).
  std::map<LandmarkId, Eigen::Matrix2d> landmark_covariances;  ///< EKF only.
  double seconds = 0.0;
  int covariance_failures = 0;
  /// Smoothers: landmarks out of the state at the end, and observations of a
  /// marginalised landmark that started it afresh (policy "+landmarks").
  int marginalised_landmarks = 0;
  int restarted_landmarks = 0;
  /// Smoothers with nearest-neighbour association: what it did.
  SmootherAssociationStats association;
  /// Peak resident memory while this estimator ran, above the process' RSS
  /// when it started (Linux: VmHWM reset through /proc/self/clear_refs after
  /// malloc_trim). NaN where the kernel does not allow the reset.
  double peak_memory_mb = 0.0;
};

/// Runs the estimators selected in `options`; traces in the order ekf,
/// smoother, smoother_marg (those that ran).
Status RunComparison(
    const Graph& graph,
    const std::vector<std::vector<UnicycleControl>>* controls_per_pose,
    const ComparisonOptions& options, std::vector<EstimatorTrace>* traces);

/// e^T P^-1 e with e = estimate - reference (heading wrapped); NaN when P is
/// not positive definite.
double PoseNees(const Eigen::Vector3d& estimate, const Eigen::Matrix3d& P,
                const Eigen::Vector3d& reference);

/// Two-sided 95 % bounds of the run-averaged NEES of a `dof`-dimensional
/// state over `runs` runs: chi2(0.025, dof runs) / runs, chi2(0.975, ..) /
/// runs.
void NeesBounds(int dof, int runs, double* low, double* high);

}  // namespace splam
