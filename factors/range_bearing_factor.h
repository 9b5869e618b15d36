// Point landmark observed as range [m] and bearing [rad] from the robot.
//
//   p = R(theta_a)^T (p_w - t_a)
//   h(T_w_a, p_w) = ( |p|, atan2(p_y, p_x) )
//   r = U * ( h_range - z_range, wrap(h_bearing - z_bearing) )
// Bearing is counter-clockwise from the robot's x axis.
// Parameter blocks: T_w_a (x, y, theta), p_w (x, y).
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/sized_cost_function.h>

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

/// The same residual with hand-written Jacobians. Range-bearing factors are
/// most of a point-landmark window's residuals, and each is evaluated by
/// every solve and by the smoother's boundary test: the autodiff version
/// (dual numbers through atan2, sqrt and sincos) was about a tenth of the
/// per-step time. With d = p_w - t_a and p = R^T d (robot frame), r = |p|:
///   dp/dt_a = -R^T,  dp/dtheta = (p_y, -p_x),  dp/dp_w = R^T,
///   d(range, bearing)/dp = [p^T / r; (-p_y, p_x) / r^2].
/// A landmark at the sensor (r = 0) has no bearing: the evaluation fails.
/// tests/factors/landmark_factors_test.cc checks these against numeric
/// differentiation and against the autodiff functor below.
class RangeBearingCostFunction : public ceres::SizedCostFunction<2, 3, 2> {
 public:
  RangeBearingCostFunction(double range_m, double bearing_rad,
                           const Eigen::Matrix2d& sqrt_information)
      : z_{range_m, bearing_rad, sqrt_information} {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* a = parameters[0];
    const double* l = parameters[1];
    const double c = std::cos(a[2]);
    const double s = std::sin(a[2]);
    const double dx = l[0] - a[0];
    const double dy = l[1] - a[1];
    const double px = c * dx + s * dy;
    const double py = -s * dx + c * dy;
    const double r2 = px * px + py * py;
    if (!(r2 > 0.0) || !std::isfinite(r2)) return false;
    const double r = std::sqrt(r2);
    const Eigen::Vector2d e(r - z_.range_m,
                            WrapAngle(std::atan2(py, px) - z_.bearing_rad));
    Eigen::Map<Eigen::Vector2d> r_out(residuals);
    r_out = z_.sqrt_information * e;
    if (jacobians == nullptr) return true;
    Eigen::Matrix2d dh_dp;
    dh_dp << px / r, py / r, -py / r2, px / r2;
    const Eigen::Matrix2d uh = z_.sqrt_information * dh_dp;
    Eigen::Matrix2d rt;  // R^T
    rt << c, s, -s, c;
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j(jacobians[0]);
      j.leftCols<2>() = -uh * rt;
      j.col(2) = uh * Eigen::Vector2d(py, -px);
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 2, Eigen::RowMajor>> j(jacobians[1]);
      j = uh * rt;
    }
    return true;
  }

 private:
  struct Measurement {
    double range_m;
    double bearing_rad;
    Eigen::Matrix2d sqrt_information;
  } z_;
};

/// The autodiff functor: the model's reference definition (kept for the
/// Jacobian test of RangeBearingCostFunction and for users who compose it).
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
    const Vector2<T> e(h(0) - T(range_m_),
                       WrapAngle(T(h(1) - T(bearing_rad_))));
    Eigen::Map<Vector2<T>> r(residual);
    r = Whiten<T, 2>(sqrt_information_, e);
    return true;
  }

  /// The analytic cost function (RangeBearingCostFunction).
  static std::unique_ptr<ceres::CostFunction> Create(
      double range_m, double bearing_rad,
      const Eigen::Matrix2d& sqrt_information) {
    return std::make_unique<RangeBearingCostFunction>(range_m, bearing_rad,
                                                      sqrt_information);
  }
  /// The autodiff cost function of this functor.
  static std::unique_ptr<ceres::CostFunction> CreateAutoDiff(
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
