// SE(2) geometry on poses stored as (x [m], y [m], theta [rad]).
//
// A pose T_w_b = (x, y, theta) maps points from frame b into frame w:
//   p_w = R(theta) * p_b + t.
// Compose(T_w_a, T_a_b) = T_w_b, Inverse(T_w_a) = T_a_w,
// Between(T_w_a, T_w_b) = T_a_b = T_w_a^-1 * T_w_b (thesis eq. 5.42, gamma).
// All functions are templates so that Ceres autodiff, the EKF, the planner and
// the simulators share one implementation (ARCHITECTURE rule 1). Output angles
// are wrapped to (-pi, pi].
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "factors/angle.h"

namespace splam {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Vector2 = Eigen::Matrix<T, 2, 1>;

/// Rotation matrix R(theta).
template <typename T>
Eigen::Matrix<T, 2, 2> Rotation2(const T& theta) {
  using std::cos;
  using std::sin;
  const T c = cos(theta);
  const T s = sin(theta);
  Eigen::Matrix<T, 2, 2> r;
  r << c, -s, s, c;
  return r;
}

/// T_w_b = T_w_a * T_a_b.
template <typename T>
Vector3<T> Compose(const Vector3<T>& T_w_a, const Vector3<T>& T_a_b) {
  const Vector2<T> t =
      T_w_a.template head<2>() + Rotation2(T_w_a(2)) * T_a_b.template head<2>();
  return Vector3<T>(t(0), t(1), WrapAngle(T(T_w_a(2) + T_a_b(2))));
}

/// T_a_w = T_w_a^-1.
template <typename T>
Vector3<T> Inverse(const Vector3<T>& T_w_a) {
  const Vector2<T> t =
      -(Rotation2(T_w_a(2)).transpose() * T_w_a.template head<2>());
  return Vector3<T>(t(0), t(1), WrapAngle(T(-T_w_a(2))));
}

/// T_a_b = T_w_a^-1 * T_w_b (the relative pose of b seen from a).
template <typename T>
Vector3<T> Between(const Vector3<T>& T_w_a, const Vector3<T>& T_w_b) {
  const Vector2<T> t = Rotation2(T_w_a(2)).transpose() *
                       (T_w_b.template head<2>() - T_w_a.template head<2>());
  return Vector3<T>(t(0), t(1), WrapAngle(T(T_w_b(2) - T_w_a(2))));
}

/// p_w = T_w_a * p_a.
template <typename T>
Vector2<T> TransformPoint(const Vector3<T>& T_w_a, const Vector2<T>& p_a) {
  return T_w_a.template head<2>() + Rotation2(T_w_a(2)) * p_a;
}

/// p_a = T_w_a^-1 * p_w.
template <typename T>
Vector2<T> InverseTransformPoint(const Vector3<T>& T_w_a,
                                 const Vector2<T>& p_w) {
  return Rotation2(T_w_a(2)).transpose() * (p_w - T_w_a.template head<2>());
}

}  // namespace splam
