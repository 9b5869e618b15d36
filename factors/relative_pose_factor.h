// Relative-pose (odometry / loop-closure) factor between SE(2) poses a and b.
//
//   e = Log( T_ab_measured^-1 * T_w_a^-1 * T_w_b )  =  (e_x, e_y,
//   wrap(e_theta)) r = U * e,  U^T U = Omega (information of the measurement)
//
// This is the g2o / GTSAM error: the translation error is expressed in the
// MEASUREMENT's frame. (Ceres' pose_graph_2d example expresses it in pose a's
// frame and whitens with L instead of L^T; with anisotropic information that
// reaches a different optimum: 118,576 vs 1774.5 on manhattan.g2o.)
// Parameter blocks: T_w_a (x, y, theta), T_w_b (x, y, theta).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <memory>

#include "factors/noise.h"
#include "factors/se2.h"

namespace splam {

/// The relative-pose error e(T_w_a, T_w_b; T_ab_measured), unwhitened.
template <typename T>
Vector3<T> RelativePoseError(const Vector3<T>& T_w_a, const Vector3<T>& T_w_b,
                             const Eigen::Vector3d& T_ab_measured) {
  return Between(Vector3<T>(T_ab_measured.cast<T>()), Between(T_w_a, T_w_b));
}

class RelativePoseFactor {
 public:
  RelativePoseFactor(const Eigen::Vector3d& T_ab_measured,
                     const Eigen::Matrix3d& sqrt_information)
      : T_ab_measured_(T_ab_measured), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, const T* const T_w_b,
                  T* residual) const {
    const Vector3<T> e = RelativePoseError(
        Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)),
        Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_b)), T_ab_measured_);
    Eigen::Map<Vector3<T>> r(residual);
    r = Whiten<T, 3>(sqrt_information_, e);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(
      const Eigen::Vector3d& T_ab_measured,
      const Eigen::Matrix3d& sqrt_information) {
    return std::make_unique<
        ceres::AutoDiffCostFunction<RelativePoseFactor, 3, 3, 3>>(
        new RelativePoseFactor(T_ab_measured, sqrt_information));
  }

 private:
  Eigen::Vector3d T_ab_measured_;
  Eigen::Matrix3d sqrt_information_;
};

}  // namespace splam
