#include "solvers/eif.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

#include "factors/angle.h"
#include "factors/bearing_factor.h"
#include "factors/noise.h"

namespace splam {

Status TargetEif::AddTarget(const Eigen::Vector2d& mean,
                            const Eigen::Matrix2d& information, int* id) {
  if (!mean.allFinite())
    return Status::Error("target prior mean is not finite");
  const Status spd = ValidateSpd<2>(information, "target prior information");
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

Status TargetEif::Update(const std::vector<BearingObservation>& observations) {
  for (size_t k = 0; k < observations.size(); ++k) {
    const BearingObservation& o = observations[k];
    const std::string where = "observation " + std::to_string(k);
    if (o.target < 0 || o.target >= num_targets()) {
      return Status::Error(where + ": unknown target id " +
                           std::to_string(o.target));
    }
    if (!o.sensor_pose.allFinite() || !std::isfinite(o.bearing_rad)) {
      return Status::Error(where + ": pose or bearing is not finite");
    }
    if (!(std::isfinite(o.sigma_rad) && o.sigma_rad > 0.0)) {
      return Status::Error(where + ": sigma must be finite and > 0");
    }
    if ((o.sensor_pose.head<2>() - means_[o.target]).norm() < 1e-9) {
      return Status::Error(where + ": sensor is on the target estimate");
    }
  }
  std::vector<Eigen::Matrix2d> added(num_targets(), Eigen::Matrix2d::Zero());
  std::vector<Eigen::Vector2d> vector(num_targets(), Eigen::Vector2d::Zero());
  for (const BearingObservation& o : observations) {
    Eigen::Matrix<double, 1, 2> H;
    double innovation;
    BearingJacobianAndInnovation(o, means_[o.target], &H, &innovation);
    const double w = 1.0 / (o.sigma_rad * o.sigma_rad);
    added[o.target] += w * H.transpose() * H;
    vector[o.target] += w * H.transpose() * innovation;
  }
  std::vector<Eigen::Matrix2d> new_information = information_;
  std::vector<Eigen::Vector2d> new_means = means_;
  for (int j = 0; j < num_targets(); ++j) {
    new_information[j] += added[j];
    Eigen::LLT<Eigen::Matrix2d> llt(new_information[j]);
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

Eigen::Matrix2d TargetEif::Covariance(int j) const {
  return information_[j].inverse();
}

}  // namespace splam
