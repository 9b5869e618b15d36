// Unicycle motion model (thesis eq. 5.19-5.21) and odometry integration into a
// relative pose with covariance (eq. 5.40-5.42).
//
// One step with control u = (v [m/s], omega [rad/s]) over dt [s]:
//   x' = x + v dt cos(theta + omega dt)
//   y' = y + v dt sin(theta + omega dt)
//   theta' = theta + omega dt                                      (eq. 5.19)
// Control noise P_w = diag(sigma_v^2, sigma_omega^2) (eq. 5.20); stabilising
// noise Q = q * I * dt (q = 1e-6 in the thesis, eq. 5.21), added only while the
// robot moves: a stationary robot with no features would otherwise grow its
// covariance without bound.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "factors/se2.h"

namespace splam {

struct UnicycleControl {
  double v_mps = 0.0;
  double omega_radps = 0.0;
  double dt_s = 0.0;

  bool IsMoving() const { return v_mps != 0.0 || omega_radps != 0.0; }
};

struct UnicycleNoise {
  double sigma_v_mps = 0.0;
  double sigma_omega_radps = 0.0;
  double stabilising_noise_per_s = 1e-6;  ///< q in Q = q * I * dt.
};

/// One step of eq. 5.19, with the Jacobians d x'/d x (3x3) and d x'/d u (3x2)
/// when requested.
template <typename T>
Vector3<T> UnicycleStep(const Vector3<T>& pose, const T& v_mps,
                        const T& omega_radps, double dt_s,
                        Eigen::Matrix<T, 3, 3>* d_next_d_pose = nullptr,
                        Eigen::Matrix<T, 3, 2>* d_next_d_control = nullptr) {
  using std::cos;
  using std::sin;
  const T heading = pose(2) + omega_radps * T(dt_s);
  const T c = cos(heading);
  const T s = sin(heading);
  if (d_next_d_pose != nullptr) {
    *d_next_d_pose << T(1), T(0), -v_mps * T(dt_s) * s,  //
        T(0), T(1), v_mps * T(dt_s) * c,                 //
        T(0), T(0), T(1);
  }
  if (d_next_d_control != nullptr) {
    const T dt2 = T(dt_s * dt_s);
    *d_next_d_control << T(dt_s) * c, -v_mps * dt2 * s,  //
        T(dt_s) * s, v_mps * dt2 * c,                    //
        T(0), T(dt_s);
  }
  return Vector3<T>(pose(0) + v_mps * T(dt_s) * c,
                    pose(1) + v_mps * T(dt_s) * s, heading);
}

/// A relative pose T_a_b with its covariance Lambda.
struct RelativePoseWithCovariance {
  Eigen::Vector3d T_a_b = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

/// The information matrix to give a RelativePoseFactor for this odometry.
/// Lambda is the covariance of (true - measured) T_a_b in pose a's frame,
/// while the factor's error T_ab_measured^-1 T_a^-1 T_b expresses the
/// translation in the measured frame b: with J = diag(R(theta_ab)^T, 1),
/// information = J Lambda^-1 J^T. (Using Lambda^-1 directly gives an odometry
/// NEES of 4.0 instead of 3 on anisotropic Lambda.) Lambda must be SPD.
Eigen::Matrix3d RelativePoseFactorInformation(
    const RelativePoseWithCovariance& odometry);

/// Integrates controls from the identity (eq. 5.40): the relative pose between
/// two observation steps and its covariance Lambda. The heading of T_a_b is
/// wrapped to (-pi, pi].
RelativePoseWithCovariance IntegrateOdometry(
    const std::vector<UnicycleControl>& controls, const UnicycleNoise& noise);

}  // namespace splam
