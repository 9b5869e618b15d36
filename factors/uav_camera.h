// UAV kinematics and downward camera of thesis section 3.8.2 (eq. 3.29-3.36).
//
// Frames: world x, y horizontal, z up [m]; yaw phi counter-clockwise from +x;
// body frame x forward, y left, z up (so positive roll psi banks to the
// right, positive pitch rho puts the nose down). UAV state as the thesis
// writes its location and attitude: (x, y, z, psi, rho, phi).
//
// Kinematics. Eq. 3.29-3.34 under the thesis' conditions (altitude fixed,
// speed constant V_c, roll set by the planner) reduce to a unicycle at speed
// V_c whose yaw rate is the coordinated-turn rate of eq. 3.32,
//   d phi / dt = -g tan(psi) / V_c,
// and L_i = L_{i-1} + V dt with V = V_c (cos phi, sin phi, 0) (eq. 3.33);
// factors/motion_model.h UnicycleStep integrates that. Roll is the control
// (|psi| <= psi_max); it is held over a step.
//
// Camera (eq. 3.35-3.36): z = (theta, varphi) with
//   theta  = atan2(y_t - y, x_t - x)                        (world azimuth)
//   varphi = atan2(z_t - z, |(x_t - x, y_t - y) + o|)
//   o      = (z - z_t) [tan(rho) (cos phi, sin phi)
//                       + tan(psi) (cos(phi - pi/2), sin(phi - pi/2))]
// o is the footprint shift of eq. 3.36: the camera axis meets the target's
// plane at c = (x, y) - o (banked right, the belly and so the camera face
// left; nose down, they face back), so |d + o| is the horizontal distance of
// the target from the footprint centre and varphi = -pi/2 there. The target
// is in view when the angle off the camera axis, atan(|d + o| / (z - z_t)),
// is at most the half field of view: the thesis' footprint is the disc of
// radius (z - z_t) tan(fov) around c.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "factors/angle.h"
#include "factors/se2.h"

namespace splam {

template <typename T>
using Vector6 = Eigen::Matrix<T, 6, 1>;

constexpr double kGravityMps2 = 9.8;  // the thesis' value (eq. 3.32)

/// Yaw rate [rad/s] of a coordinated turn at bank `roll` (eq. 3.32).
template <typename T>
T CoordinatedTurnRate(const T& roll_rad, double speed_mps) {
  using std::tan;
  return T(-kGravityMps2) * tan(roll_rad) / T(speed_mps);
}

/// The UAV state (x, y, z, roll, pitch, yaw) from a planar pose (x, y, yaw).
template <typename T>
Vector6<T> UavState(const Vector3<T>& pose, const T& altitude_m,
                    const T& roll_rad, const T& pitch_rad) {
  Vector6<T> s;
  s << pose(0), pose(1), altitude_m, roll_rad, pitch_rad, pose(2);
  return s;
}

/// Eq. 3.36: (x_offset, y_offset) for a sensor `height` above the target.
template <typename T>
Vector2<T> CameraFootprintOffset(const T& height, const T& roll, const T& pitch,
                                 const T& yaw) {
  using std::cos;
  using std::sin;
  using std::tan;
  const T tp = tan(pitch), tr = tan(roll), c = cos(yaw), s = sin(yaw);
  // cos(phi - pi/2) = sin(phi), sin(phi - pi/2) = -cos(phi).
  return Vector2<T>(height * (tp * c + tr * s), height * (tp * s - tr * c));
}

/// Where the camera axis meets the plane z = target_z: (x, y) - o.
template <typename T>
Vector2<T> CameraFootprintCentre(const Vector6<T>& uav, const T& target_z) {
  return uav.template head<2>() -
         CameraFootprintOffset<T>(uav(2) - target_z, uav(3), uav(4), uav(5));
}

/// Eq. 3.35 without noise: (azimuth, elevation) [rad].
template <typename T>
Vector2<T> ObserveUavCamera(const Vector6<T>& uav, const Vector3<T>& target) {
  using std::atan2;
  using std::sqrt;
  const T dx = target(0) - uav(0), dy = target(1) - uav(1);
  const Vector2<T> o =
      CameraFootprintOffset<T>(uav(2) - target(2), uav(3), uav(4), uav(5));
  const T ux = dx + o(0), uy = dy + o(1);
  return Vector2<T>(atan2(dy, dx),
                    atan2(target(2) - uav(2), sqrt(ux * ux + uy * uy)));
}

/// d ObserveUavCamera / d target (2x3), analytic (the planner's inner loop;
/// checked against autodiff and numeric differences in
/// tests/factors/uav_camera_test). With d = target - (x, y), w = z_t - z,
/// o = -w k, u = d + o, s = |u|:
///   d theta  / d (x_t, y_t) = (-d_y, d_x) / |d|^2,  d theta / d z_t = 0
///   d varphi / d (x_t, y_t) = -w u^T / (s (s^2 + w^2))
///   d varphi / d z_t        = (s + w u.k / s) / (s^2 + w^2)
/// Undefined (non-finite) directly below the UAV or at the footprint centre.
template <typename T>
Eigen::Matrix<T, 2, 3> UavCameraTargetJacobian(const Vector6<T>& uav,
                                               const Vector3<T>& target) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  using std::tan;
  const T dx = target(0) - uav(0), dy = target(1) - uav(1);
  const T w = target(2) - uav(2);
  const T tp = tan(uav(4)), tr = tan(uav(3)), c = cos(uav(5)),
          s_yaw = sin(uav(5));
  const T kx = tp * c + tr * s_yaw, ky = tp * s_yaw - tr * c;
  const T ux = dx - w * kx, uy = dy - w * ky;
  const T s = sqrt(ux * ux + uy * uy);
  const T d2 = dx * dx + dy * dy;
  const T q = s * s + w * w;
  Eigen::Matrix<T, 2, 3> H;
  H(0, 0) = -dy / d2;
  H(0, 1) = dx / d2;
  H(0, 2) = T(0);
  H(1, 0) = -w * ux / (s * q);
  H(1, 1) = -w * uy / (s * q);
  H(1, 2) = (s + w * (ux * kx + uy * ky) / s) / q;
  return H;
}

/// True when the target is below the UAV and inside the camera's footprint
/// (angle off the camera axis <= fov_half_angle_rad).
inline bool UavCameraSees(const Vector6<double>& uav,
                          const Eigen::Vector3d& target,
                          double fov_half_angle_rad) {
  const double height = uav(2) - target(2);
  if (!(height > 0.0)) return false;
  const Eigen::Vector2d c = CameraFootprintCentre<double>(uav, target(2));
  return (target.head<2>() - c).norm() <= height * std::tan(fov_half_angle_rad);
}

}  // namespace splam
