// Drives an Ekf over a sequence of steps (motion, then the observations made
// at the new pose), the EKF counterpart of graph_runner.h.
//
// A step's motion is either the raw controls since the previous step (one
// Predict per control, as the thesis does: eq. 5.23-5.26 at every control
// step) or one relative-pose odometry measurement (PredictRelative), for
// data sets that only store integrated odometry (g2o, Victoria Park).
#pragma once

#include <functional>
#include <vector>

#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"
#include "solvers/ekf.h"

namespace splam {

struct EkfStep {
  PoseId pose = 0;  ///< the graph pose this step ends at.
  /// Controls since the previous step; when empty, `T_ab` / `information`
  /// (odometry from the previous step's pose) is used, unless this is the
  /// first step.
  std::vector<UnicycleControl> controls;
  bool has_odometry = false;
  Eigen::Vector3d T_ab = Eigen::Vector3d::Zero();
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  std::vector<EkfObservation> observations;
};

/// A Graph in pose order as EKF steps: step i ends at graph.poses[i]; its
/// odometry is the kRelativePose edge from pose i-1 to pose i and its
/// observations are the landmark edges of pose i (kPoint, kRangeBearing,
/// kLine; their landmark id is the known association). Errors: a pose
/// without an odometry edge from its predecessor, edges to other poses
/// (loop closures: an EKF cannot use them), unsupported edge kinds, unknown
/// ids. `controls_per_pose` (optional, one vector per pose, the first one
/// empty) replaces the odometry edges by the raw controls.
Status GraphToEkfSteps(
    const Graph& graph,
    const std::vector<std::vector<UnicycleControl>>* controls_per_pose,
    std::vector<EkfStep>* steps);

struct EkfRunSummary {
  int steps = 0;
  int features = 0;
  double seconds = 0.0;
  std::vector<double> step_ms;  ///< wall time of each step (motion + update).
  double p50_step_ms = 0.0;
  double p99_step_ms = 0.0;
  double max_step_ms = 0.0;
};

/// Runs the steps from `T_w_0` with covariance `P_0`; `after_step(k, ekf)`
/// (optional) sees the filter after every step. Stops at the first error,
/// whose message names the step's pose id.
Status RunEkf(const std::vector<EkfStep>& steps, const Eigen::Vector3d& T_w_0,
              const Eigen::Matrix3d& P_0, Ekf* ekf, EkfRunSummary* summary,
              const std::function<void(int, const Ekf&)>& after_step = {});

}  // namespace splam
