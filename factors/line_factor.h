// Line feature (alpha, d) observed in the robot frame (thesis
// eq. 5.1, 5.8, 5.11).
//
// A line is { p : p . (cos alpha, sin alpha) = d }, alpha in (-pi, pi].
// ONE observation model (ARCHITECTURE rule 2): transform the world line into
// the robot frame,
//   alpha_r = alpha - theta,   d_r = d - x cos(alpha) - y sin(alpha),
// and if d_r < 0 flip it: (alpha_r, d_r) <- (alpha_r + pi, -d_r). This is
// eq. 5.8 (case 1) and eq. 5.11 (case 2) in one. alpha_r is wrapped.
//   r = U * ( wrap(alpha_r - z_alpha), d_r - z_d )
// Parameter blocks: T_w_a (x, y, theta), line_w (alpha, d).
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <cmath>
#include <memory>

#include "factors/noise.h"
#include "factors/se2.h"

namespace splam {

/// The line model h(x, lambda): world line -> robot-frame (alpha, d >= 0).
template <typename T>
Vector2<T> ObserveLine(const Vector3<T>& T_w_a, const Vector2<T>& line_w) {
  using std::cos;
  using std::sin;
  T alpha_r = line_w(0) - T_w_a(2);
  T d_r = line_w(1) - T_w_a(0) * cos(line_w(0)) - T_w_a(1) * sin(line_w(0));
  if (d_r < T(0)) {
    d_r = -d_r;
    alpha_r = alpha_r + T(kPi);
  }
  return Vector2<T>(WrapAngle(alpha_r), d_r);
}

/// Inverse model: the world line (alpha, d >= 0) of a robot-frame line.
template <typename T>
Vector2<T> LineToWorld(const Vector3<T>& T_w_a, const Vector2<T>& line_a) {
  using std::cos;
  using std::sin;
  T alpha = line_a(0) + T_w_a(2);
  T d = line_a(1) + T_w_a(0) * cos(alpha) + T_w_a(1) * sin(alpha);
  if (d < T(0)) {
    d = -d;
    alpha = alpha + T(kPi);
  }
  return Vector2<T>(WrapAngle(alpha), d);
}

class LineFactor {
 public:
  LineFactor(const Eigen::Vector2d& line_a_measured,
             const Eigen::Matrix2d& sqrt_information)
      : line_a_measured_(line_a_measured),
        sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* const T_w_a, const T* const line_w,
                  T* residual) const {
    const Vector2<T> h =
        ObserveLine(Vector3<T>(Eigen::Map<const Vector3<T>>(T_w_a)),
                    Vector2<T>(Eigen::Map<const Vector2<T>>(line_w)));
    const Vector2<T> e(WrapAngle(T(h(0) - T(line_a_measured_(0)))),
                       h(1) - T(line_a_measured_(1)));
    Eigen::Map<Vector2<T>> r(residual);
    r = Whiten<T, 2>(sqrt_information_, e);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(
      const Eigen::Vector2d& line_a_measured,
      const Eigen::Matrix2d& sqrt_information) {
    return std::make_unique<ceres::AutoDiffCostFunction<LineFactor, 2, 3, 2>>(
        new LineFactor(line_a_measured, sqrt_information));
  }

 private:
  Eigen::Vector2d line_a_measured_;
  Eigen::Matrix2d sqrt_information_;
};

}  // namespace splam
