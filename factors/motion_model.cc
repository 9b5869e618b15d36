#include "factors/motion_model.h"

#include <Eigen/Cholesky>

namespace splam {

RelativePoseWithCovariance IntegrateOdometry(
    const std::vector<UnicycleControl>& controls, const UnicycleNoise& noise) {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
  Eigen::Matrix2d p_w = Eigen::Matrix2d::Zero();
  p_w(0, 0) = noise.sigma_v_mps * noise.sigma_v_mps;
  p_w(1, 1) = noise.sigma_omega_radps * noise.sigma_omega_radps;
  for (const UnicycleControl& u : controls) {
    Eigen::Matrix3d gamma;
    Eigen::Matrix<double, 3, 2> upsilon;
    x = UnicycleStep<double>(x, u.v_mps, u.omega_radps, u.dt_s, &gamma,
                             &upsilon);
    p = gamma * p * gamma.transpose() + upsilon * p_w * upsilon.transpose();
    if (u.IsMoving()) {
      p += noise.stabilising_noise_per_s * u.dt_s * Eigen::Matrix3d::Identity();
    }
  }
  RelativePoseWithCovariance out;
  out.T_a_b = Eigen::Vector3d(x(0), x(1), WrapAngle(x(2)));
  out.covariance = 0.5 * (p + p.transpose());
  return out;
}

Eigen::Matrix3d RelativePoseFactorInformation(
    const RelativePoseWithCovariance& odometry) {
  Eigen::Matrix3d j = Eigen::Matrix3d::Identity();
  j.topLeftCorner<2, 2>() = Rotation2(odometry.T_a_b(2)).transpose();
  const Eigen::Matrix3d lambda_inverse =
      odometry.covariance.llt().solve(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d information = j * lambda_inverse * j.transpose();
  return 0.5 * (information + information.transpose());
}

}  // namespace splam
