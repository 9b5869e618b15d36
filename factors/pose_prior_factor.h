// Prior on one SE(2) pose (g2o EDGE_SE2_PRIOR form).
//
//   e = Log( T_w_prior^-1 * T_w_a ) = (e_x, e_y, wrap(e_theta)),  r = U * e.
// Parameter block: T_w_a (x, y, theta).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <memory>

#include "factors/noise.h"
#include "factors/se2.h"

namespace splam {

class PosePriorFactor {
 public:
  PosePriorFactor(const Eigen::Vector3d& T_w_prior,
                  const Eigen::Matrix3d& sqrt_information)
      : T_w_prior_(T_w_prior), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, T* residual) const {
    const Vector3<T> e =
        Between(Vector3<T>(T_w_prior_.cast<T>()),
                Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)));
    Eigen::Map<Vector3<T>> r(residual);
    r = Whiten<T, 3>(sqrt_information_, e);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(
      const Eigen::Vector3d& T_w_prior,
      const Eigen::Matrix3d& sqrt_information) {
    return std::make_unique<ceres::AutoDiffCostFunction<PosePriorFactor, 3, 3>>(
        new PosePriorFactor(T_w_prior, sqrt_information));
  }

 private:
  Eigen::Vector3d T_w_prior_;
  Eigen::Matrix3d sqrt_information_;
};

}  // namespace splam
