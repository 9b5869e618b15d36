// Extended information filter for stationary point targets observed with
// bearing-only sensors at known poses (thesis 3.4, eq. 3.12-3.13).
//
// At each time step every robot's bearings are fused at once:
//   I_j    <- I_j + sum_n H_jn^T R_n^-1 H_jn
//   lambda <- lambda + I_j^-1 sum_n H_jn^T R_n^-1 wrap(z_jn - h(x_n, lambda))
// with H_jn = d h / d lambda at (x_n, lambda before the update), h the one
// bearing model factors/bearing_factor.h ObserveBearing (its Jacobian is
// taken by autodiff). There is no prediction: targets do not move.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "factors/status.h"

namespace splam {

struct BearingObservation {
  int target = -1;
  Eigen::Vector3d sensor_pose =
      Eigen::Vector3d::Zero();  ///< T_w_s (x, y, theta)
  double bearing_rad = 0.0;     ///< in the sensor frame
  double sigma_rad = 0.0;
};

class TargetEif {
 public:
  /// Adds a target with a prior (mean [m], information [1/m^2], 2x2 SPD).
  Status AddTarget(const Eigen::Vector2d& mean,
                   const Eigen::Matrix2d& information, int* id);

  /// One time step (eq. 3.12). All observations are validated first (known
  /// target, finite values, sigma > 0, sensor not on the target); on error
  /// the estimate is unchanged.
  Status Update(const std::vector<BearingObservation>& observations);

  int num_targets() const { return static_cast<int>(means_.size()); }
  const Eigen::Vector2d& mean(int j) const { return means_[j]; }
  const Eigen::Matrix2d& information(int j) const { return information_[j]; }
  Eigen::Matrix2d Covariance(int j) const;

 private:
  std::vector<Eigen::Vector2d> means_;
  std::vector<Eigen::Matrix2d> information_;
};

/// d h / d target and the innovation wrap(z - h) of one bearing at `target`.
void BearingJacobianAndInnovation(const BearingObservation& observation,
                                  const Eigen::Vector2d& target,
                                  Eigen::Matrix<double, 1, 2>* H,
                                  double* innovation);

}  // namespace splam
