// The estimator inside the active-SLAM loop (planning/active_slam_loop.h):
// the EKF (solvers/ekf.h) or the smoother (solvers/smoother.h), behind one
// interface, so that the loop, the planner and the pictures are the same for
// both. Each gives the planner the same belief: the mean
// [x y theta, f_1 x y, f_2 x y, ...] of the current pose and the features in
// feature_ids() order, and their joint covariance.
//
//   ekf       the EKF's own mean and covariance (features in the order they
//             were first seen).
//   smoother  a Ceres smoother over every pose and feature (one pose per
//             step, odometry factors from the measured control through
//             IntegrateOdometry, range-bearing factors), updated incrementally
//             (Smoother::Update) and optionally marginalised
//             (MarginalizationOptions, as `splam solve --marg`); the belief is
//             the current estimate of the newest pose and of every feature
//             still in the problem, and the joint marginal covariance of
//             {newest pose, those features} (Smoother::MarginalCovariance,
//             CHOLMOD), i.e. the smoother's answer to the query the EKF
//             answers for free. With a "+landmarks" policy, features no kept
//             pose observes leave the belief (and restart when seen again).
//
// Both start from the start pose known exactly (zero covariance: the gauge)
// and are told exactly the simulator's noises.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"
#include "solvers/ekf.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {

struct ActiveEstimatorOptions {
  /// A pose every 0.08 m with features in view for ~60 steps: the windows'
  /// small per-step drift piles up faster than on datasets with sparser
  /// poses, so the smoother's drift budget is tighter here (ch4-attractor
  /// seed 1, 3000 steps: mean pose NEES 4.96 with the Smoother's default
  /// budget 1, 2.79 with 0.05, 5.16 with none).
  ActiveEstimatorOptions() { smoother.drift_tolerance = 0.05; }

  std::string name = "ekf";  ///< "ekf" or "smoother".
  UnicycleNoise motion_noise;
  /// Smoother only.
  SmootherOptions smoother;
  MarginalizationOptions marginalization;
};

class ActiveEstimator {
 public:
  virtual ~ActiveEstimator() = default;
  /// The start pose, known exactly.
  virtual Status Initialize(const Eigen::Vector3d& T_w_start) = 0;
  /// Observations (range-bearing, known association) at the current pose.
  virtual Status Observe(const std::vector<EkfObservation>& observations) = 0;
  /// The robot moved with this measured control; then Observe.
  virtual Status Step(const UnicycleControl& measured,
                      const std::vector<EkfObservation>& observations) = 0;
  /// The belief (see the file comment). Valid after Initialize.
  virtual const Eigen::VectorXd& mean() const = 0;
  virtual const Eigen::MatrixXd& covariance() const = 0;
  virtual const std::vector<LandmarkId>& feature_ids() const = 0;
  int StateDim() const { return static_cast<int>(mean().size()); }
  int NumFeatures() const { return static_cast<int>(feature_ids().size()); }
  Eigen::Vector3d Pose() const { return mean().head<3>(); }
};

/// Known names, for error messages: "ekf, smoother".
const char* ActiveEstimatorNames();

/// Errors: unknown name (listing the known ones), invalid options.
Status CreateActiveEstimator(const ActiveEstimatorOptions& options,
                             std::unique_ptr<ActiveEstimator>* estimator);

}  // namespace splam
