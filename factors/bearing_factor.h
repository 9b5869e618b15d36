// 2D bearing-only observation of a point target (thesis eq. 3.28).
//
//   h(T_w_a, p_w) = atan2(p_y - y_a, p_x - x_a) - theta_a     [rad, wrapped]
//   r = sqrt_information * wrap(h - z)
// Parameter blocks: T_w_a (x, y, theta), p_w (x, y).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <cmath>
#include <memory>

#include "factors/se2.h"

namespace splam {

/// The bearing-only model h(x, lambda).
template <typename T>
T ObserveBearing(const Vector3<T>& T_w_a, const Vector2<T>& p_w) {
  using std::atan2;
  return WrapAngle(T(atan2(p_w(1) - T_w_a(1), p_w(0) - T_w_a(0)) - T_w_a(2)));
}

class BearingFactor {
 public:
  /// sqrt_information = 1 / sigma_bearing [1/rad].
  BearingFactor(double bearing_rad, double sqrt_information)
      : bearing_rad_(bearing_rad), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, const T* const p_w, T* residual) const {
    const T h = ObserveBearing(Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)),
                               Vector2<T>(Eigen::Map<const Vector2<T>>(p_w)));
    residual[0] = T(sqrt_information_) * WrapAngle(T(h - T(bearing_rad_)));
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(double bearing_rad,
                                                     double sqrt_information) {
    return std::make_unique<
        ceres::AutoDiffCostFunction<BearingFactor, 1, 3, 2>>(
        new BearingFactor(bearing_rad, sqrt_information));
  }

 private:
  double bearing_rad_;
  double sqrt_information_;
};

}  // namespace splam
