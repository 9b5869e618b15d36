// Point landmark observed as Cartesian (x, y) in the robot frame
// (g2o EDGE_SE2_XY; Victoria Park's LANDMARK lines).
//
//   h(T_w_a, p_w) = R(theta_a)^T (p_w - t_a)            [m, robot frame]
//   r = U * (h - z)
// Parameter blocks: T_w_a (x, y, theta), p_w (x, y).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <memory>

#include "factors/noise.h"
#include "factors/se2.h"

namespace splam {

/// The robot-frame point model h(x, lambda).
template <typename T>
Vector2<T> ObservePoint(const Vector3<T>& T_w_a, const Vector2<T>& p_w) {
  return InverseTransformPoint(T_w_a, p_w);
}

class PointFactor {
 public:
  PointFactor(const Eigen::Vector2d& p_a_measured,
              const Eigen::Matrix2d& sqrt_information)
      : p_a_measured_(p_a_measured), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, const T* const p_w, T* residual) const {
    const Vector2<T> e =
        ObservePoint(Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)),
                     Vector2<T>(Eigen::Map<const Vector2<T>>(p_w))) -
        p_a_measured_.cast<T>();
    Eigen::Map<Vector2<T>> r(residual);
    r = Whiten<T, 2>(sqrt_information_, e);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(
      const Eigen::Vector2d& p_a_measured,
      const Eigen::Matrix2d& sqrt_information) {
    return std::make_unique<ceres::AutoDiffCostFunction<PointFactor, 2, 3, 2>>(
        new PointFactor(p_a_measured, sqrt_information));
  }

 private:
  Eigen::Vector2d p_a_measured_;
  Eigen::Matrix2d sqrt_information_;
};

}  // namespace splam
