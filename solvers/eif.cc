#include "solvers/eif.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <string>

#include "factors/angle.h"
#include "factors/bearing_factor.h"
#include "factors/noise.h"
#include "factors/uav_camera.h"

namespace splam {

template <class Observation>
Status TargetEifT<Observation>::AddTarget(const Vector& mean,
                                          const Matrix& information, int* id) {
  if (!mean.allFinite())
    return Status::Error("target prior mean is not finite");
  const Status spd = ValidateSpd<kDim>(information, "target prior information");
  if (!spd.ok()) return spd;
  means_.push_back(mean);
  information_.push_back(information);
  *id = num_targets() - 1;
  return Status::Ok();
}

void BearingJacobianAndInnovation(const BearingObservation& observation,
                                  const Eigen::Vector2d& target,
                                  Eigen::Matrix<double, 1, 2>* H,
                                  double* innovation) {
  using Jet = ceres::Jet<double, 2>;
  const Vector3<Jet> pose(Jet(observation.sensor_pose(0)),
                          Jet(observation.sensor_pose(1)),
                          Jet(observation.sensor_pose(2)));
  const Vector2<Jet> p(Jet(target(0), 0), Jet(target(1), 1));
  const Jet h = ObserveBearing<Jet>(pose, p);
  *H << h.v(0), h.v(1);
  *innovation = WrapAngle(observation.bearing_rad - h.a);
}

void CameraJacobianAndInnovation(const CameraObservation& observation,
                                 const Eigen::Vector3d& target,
                                 Eigen::Matrix<double, 2, 3>* H,
                                 Eigen::Vector2d* innovation) {
  *H = UavCameraTargetJacobian<double>(observation.sensor_state, target);
  const Eigen::Vector2d h =
      ObserveUavCamera<double>(observation.sensor_state, target);
  *innovation << WrapAngle(observation.z(0) - h(0)),
      WrapAngle(observation.z(1) - h(1));
}

namespace {

// The two models behind one interface for the filter.
void JacobianAndInnovation(const BearingObservation& o,
                           const Eigen::Vector2d& target,
                           Eigen::Matrix<double, 1, 2>* H,
                           Eigen::Matrix<double, 1, 1>* innovation) {
  BearingJacobianAndInnovation(o, target, H, &(*innovation)(0));
}
void JacobianAndInnovation(const CameraObservation& o,
                           const Eigen::Vector3d& target,
                           Eigen::Matrix<double, 2, 3>* H,
                           Eigen::Vector2d* innovation) {
  CameraJacobianAndInnovation(o, target, H, innovation);
}
bool AllFinite(const BearingObservation& o) {
  return o.sensor_pose.allFinite() && std::isfinite(o.bearing_rad);
}
bool AllFinite(const CameraObservation& o) {
  return o.sensor_state.allFinite() && o.z.allFinite();
}

}  // namespace

template <class Observation>
Status TargetEifT<Observation>::Update(
    const std::vector<Observation>& observations) {
  constexpr int kMeas = Observation::kMeasurementDim;
  using Jacobian = Eigen::Matrix<double, kMeas, kDim>;
  using Innovation = Eigen::Matrix<double, kMeas, 1>;
  std::vector<Matrix> added(num_targets(), Matrix::Zero());
  std::vector<Vector> vector(num_targets(), Vector::Zero());
  for (size_t k = 0; k < observations.size(); ++k) {
    const Observation& o = observations[k];
    const std::string where = "observation " + std::to_string(k);
    if (o.target < 0 || o.target >= num_targets()) {
      return Status::Error(where + ": unknown target id " +
                           std::to_string(o.target));
    }
    if (!AllFinite(o)) {
      return Status::Error(where + ": pose or measurement is not finite");
    }
    if (!(std::isfinite(o.sigma_rad) && o.sigma_rad > 0.0)) {
      return Status::Error(where + ": sigma must be finite and > 0");
    }
    Jacobian H;
    Innovation innovation;
    JacobianAndInnovation(o, means_[o.target], &H, &innovation);
    if (!H.allFinite() || !innovation.allFinite() || H.squaredNorm() > 1e18) {
      return Status::Error(where +
                           ": sensor is on the target estimate (the "
                           "measurement model is singular there)");
    }
    const double w = 1.0 / (o.sigma_rad * o.sigma_rad);
    added[o.target] += w * H.transpose() * H;
    vector[o.target] += w * H.transpose() * innovation;
  }
  std::vector<Matrix> new_information = information_;
  std::vector<Vector> new_means = means_;
  for (int j = 0; j < num_targets(); ++j) {
    new_information[j] += added[j];
    Eigen::LLT<Matrix> llt(new_information[j]);
    if (llt.info() != Eigen::Success || !new_information[j].allFinite()) {
      return Status::Error("target " + std::to_string(j) +
                           ": information lost positive definiteness");
    }
    new_means[j] += llt.solve(vector[j]);
  }
  information_ = std::move(new_information);
  means_ = std::move(new_means);
  return Status::Ok();
}

template <class Observation>
typename TargetEifT<Observation>::Matrix TargetEifT<Observation>::Covariance(
    int j) const {
  return information_[j].inverse();
}

template class TargetEifT<BearingObservation>;
template class TargetEifT<CameraObservation>;

}  // namespace splam
