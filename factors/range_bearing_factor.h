// Point landmark observed as range [m] and bearing [rad] from the robot.
//
//   p = R(theta_a)^T (p_w - t_a)
//   h(T_w_a, p_w) = ( |p|, atan2(p_y, p_x) )
//   r = U * ( h_range - z_range, wrap(h_bearing - z_bearing) )
// Bearing is counter-clockwise from the robot's x axis.
// Parameter blocks: T_w_a (x, y, theta), p_w (x, y).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <cmath>
#include <memory>

#include "factors/point_factor.h"

namespace splam {

/// The range-bearing model h(x, lambda) = (range, bearing).
template <typename T>
Vector2<T> ObserveRangeBearing(const Vector3<T>& T_w_a, const Vector2<T>& p_w) {
  using std::atan2;
  using std::sqrt;
  const Vector2<T> p = ObservePoint(T_w_a, p_w);
  return Vector2<T>(sqrt(p.squaredNorm()), atan2(p(1), p(0)));
}

/// Inverse model: the world point seen at (range, bearing) from T_w_a.
/// Templated so that the EKF's initialisation Jacobians come from this one
/// definition (autodiff).
template <typename T>
Vector2<T> RangeBearingToWorld(const Vector3<T>& T_w_a, const T& range,
                               const T& bearing) {
  using std::cos;
  using std::sin;
  return TransformPoint(T_w_a,
                        Vector2<T>(range * cos(bearing), range * sin(bearing)));
}

class RangeBearingFactor {
 public:
  RangeBearingFactor(double range_m, double bearing_rad,
                     const Eigen::Matrix2d& sqrt_information)
      : range_m_(range_m),
        bearing_rad_(bearing_rad),
        sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, const T* const p_w, T* residual) const {
    const Vector2<T> h =
        ObserveRangeBearing(Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)),
                            Vector2<T>(Eigen::Map<const Vector2<T>>(p_w)));
    const Vector2<T> e(h(0) - T(range_m_), WrapAngle(T(h(1) - T(bearing_rad_))));
    Eigen::Map<Vector2<T>> r(residual);
    r = Whiten<T, 2>(sqrt_information_, e);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(
      double range_m, double bearing_rad,
      const Eigen::Matrix2d& sqrt_information) {
    return std::make_unique<
        ceres::AutoDiffCostFunction<RangeBearingFactor, 2, 3, 2>>(
        new RangeBearingFactor(range_m, bearing_rad, sqrt_information));
  }

 private:
  double range_m_;
  double bearing_rad_;
  Eigen::Matrix2d sqrt_information_;
};

}  // namespace splam
