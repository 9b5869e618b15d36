#include "solvers/eif.h"

#include <ceres/jet.h>
#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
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
  misses_.emplace_back();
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

// Statistically linearised fusion of one observation into (mean,
// information), in place (eif.h); e_i = wrap(h(x_i) - h(m)) from the
// innovations, so angles wrap once, around h(m). False (nothing changed)
// when the result is not finite or not positive definite.
template <class Observation, int kDim>
bool FuseStatisticallyLinearised(
    const Observation& o, Eigen::Matrix<double, kDim, 1>* mean,
    Eigen::Matrix<double, kDim, kDim>* information) {
  constexpr int kMeas = Observation::kMeasurementDim;
  using Vector = Eigen::Matrix<double, kDim, 1>;
  using Matrix = Eigen::Matrix<double, kDim, kDim>;
  using Jacobian = Eigen::Matrix<double, kMeas, kDim>;
  using Meas = Eigen::Matrix<double, kMeas, 1>;
  using MeasMatrix = Eigen::Matrix<double, kMeas, kMeas>;
  const Matrix P = information->inverse();
  Eigen::LLT<Matrix> llt_P(P);
  if (llt_P.info() != Eigen::Success) return false;
  const Matrix L = llt_P.matrixL();
  Jacobian unused;
  Meas innovation_at_mean;
  JacobianAndInnovation(o, *mean, &unused, &innovation_at_mean);
  // Gauss-Hermite tensor grid, 3 nodes per dimension (-sqrt 3, 0, sqrt 3;
  // weights 1/6, 2/3, 1/6): 3^n points, exact for polynomials of degree 5
  // in each coordinate.
  int points = 1;
  for (int d = 0; d < kDim; ++d) points *= 3;
  std::vector<Vector> dx(points);
  std::vector<Meas> dz(points);
  std::vector<double> weight(points);
  Meas dz_mean = Meas::Zero();
  const double node[3] = {-std::sqrt(3.0), 0.0, std::sqrt(3.0)};
  const double node_weight[3] = {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0};
  for (int i = 0; i < points; ++i) {
    Vector unit;
    weight[i] = 1.0;
    for (int d = 0, code = i; d < kDim; ++d, code /= 3) {
      unit(d) = node[code % 3];
      weight[i] *= node_weight[code % 3];
    }
    dx[i] = L * unit;
    Meas innovation;
    JacobianAndInnovation(o, Vector(*mean + dx[i]), &unused, &innovation);
    for (int r = 0; r < kMeas; ++r) {
      dz[i](r) = WrapAngle(innovation_at_mean(r) - innovation(r));
    }
    dz_mean += weight[i] * dz[i];
  }
  Eigen::Matrix<double, kDim, kMeas> P_xz =
      Eigen::Matrix<double, kDim, kMeas>::Zero();
  MeasMatrix P_zz = MeasMatrix::Zero();
  for (int i = 0; i < points; ++i) {
    const Meas d = dz[i] - dz_mean;
    P_xz += weight[i] * dx[i] * d.transpose();
    P_zz += weight[i] * d * d.transpose();
  }
  const Jacobian H = P_xz.transpose() * (*information);
  MeasMatrix linearisation_error = P_zz - H * P * H.transpose();
  linearisation_error =
      0.5 * (linearisation_error + linearisation_error.transpose().eval());
  Eigen::SelfAdjointEigenSolver<MeasMatrix> eig(linearisation_error);
  linearisation_error = eig.eigenvectors() *
                        eig.eigenvalues().cwiseMax(0.0).asDiagonal() *
                        eig.eigenvectors().transpose();
  const MeasMatrix S =
      MeasMatrix::Identity() * o.sigma_rad * o.sigma_rad + linearisation_error;
  const MeasMatrix W = S.inverse();
  Meas innovation;
  for (int r = 0; r < kMeas; ++r) {
    innovation(r) = WrapAngle(innovation_at_mean(r) - dz_mean(r));
  }
  const Matrix new_information = *information + H.transpose() * W * H;
  Eigen::LLT<Matrix> llt(new_information);
  if (llt.info() != Eigen::Success || !new_information.allFinite()) {
    return false;
  }
  const Vector new_mean = *mean + llt.solve(H.transpose() * W * innovation);
  if (!new_mean.allFinite()) return false;
  *mean = new_mean;
  *information = new_information;
  return true;
}

}  // namespace

bool EifOptions::IsValid(std::string* error) const {
  if (linearisation != EifLinearisation::kAtEstimate &&
      linearisation != EifLinearisation::kStatistical) {
    *error = "EifOptions: unknown linearisation";
    return false;
  }
  if (miss_samples < 100 || miss_samples % 2 != 0) {
    *error = "EifOptions: miss_samples must be even and >= 100, got " +
             std::to_string(miss_samples);
    return false;
  }
  return true;
}

template <class Observation>
TargetEifT<Observation>::TargetEifT(const EifOptions& options)
    : options_(options) {
  std::string error;
  CHECK(options_.IsValid(&error)) << error;
  // Antithetic pairs (u, -u): the sample mean of the untruncated set is
  // exactly zero, so a miss that removes nothing moves nothing.
  const int n = options_.miss_samples;
  miss_units_.resize(n);
  std::mt19937_64 rng(20261217);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int k = 0; k < n / 2; ++k) {
    for (int d = 0; d < kDim; ++d) miss_units_[k](d) = n01(rng);
    miss_units_[n / 2 + k] = -miss_units_[k];
  }
}

template <class Observation>
Status TargetEifT<Observation>::ApplyMiss(
    int j, std::function<bool(const Vector&)> would_detect) {
  if (j < 0 || j >= num_targets()) {
    return Status::Error("ApplyMiss: unknown target id " + std::to_string(j));
  }
  MissMemory& memory = misses_[j];
  if (memory.views.size() >= static_cast<size_t>(kMaxMissViews)) {
    memory.views.clear();  // the current belief becomes the base
  }
  const bool fresh = memory.views.empty();
  const Vector base_mean = fresh ? means_[j] : memory.base_mean;
  const Matrix base_information =
      fresh ? information_[j] : memory.base_information;
  // Samples from the current belief q = N(mean, P), weighted by
  // base(x) / q(x) and by zero where this or an earlier view since the
  // base would have detected the target: the base truncated to outside
  // all of them, by importance sampling.
  Eigen::LLT<Matrix> llt_P(Covariance(j));
  if (llt_P.info() != Eigen::Success) {
    return Status::Error("ApplyMiss: target " + std::to_string(j) +
                         ": covariance is not positive definite");
  }
  const Matrix L = llt_P.matrixL();
  const int n = static_cast<int>(miss_units_.size());
  std::vector<Vector> x(n);
  std::vector<double> log_w(n, -std::numeric_limits<double>::infinity());
  bool removes_something = false;
  double max_log_w = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const Vector& u = miss_units_[k];
    x[k] = means_[j] + L * u;
    const bool seen_now = would_detect(x[k]);
    bool seen_before = false;
    for (const auto& view : memory.views) {
      if (view(x[k])) {
        seen_before = true;
        break;
      }
    }
    if (seen_now && !seen_before) removes_something = true;
    if (seen_now || seen_before) continue;
    const Vector e = x[k] - base_mean;
    log_w[k] = -0.5 * e.dot(base_information * e) + 0.5 * u.squaredNorm();
    max_log_w = std::max(max_log_w, log_w[k]);
  }
  if (!removes_something) return Status::Ok();  // the sensor looked elsewhere
  double sum_w = 0.0, sum_w2 = 0.0;
  Vector sum = Vector::Zero();
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(log_w[k])) continue;
    const double w = std::exp(log_w[k] - max_log_w);
    sum_w += w;
    sum_w2 += w * w;
    sum += w * (x[k] - means_[j]);
  }
  // Effective sample size of the weights left.
  const double ess = sum_w > 0.0 ? sum_w * sum_w / sum_w2 : 0.0;
  if (!(ess >= n / 100.0)) {
    return Status::Error(
        "ApplyMiss: target " + std::to_string(j) + ": only " +
        std::to_string(static_cast<int>(ess)) + " of " + std::to_string(n) +
        " samples (effective) of its belief are outside the sensor's view, "
        "yet it was not detected (detection model or association error)");
  }
  const Vector shift = sum / sum_w;
  Matrix covariance = Matrix::Zero();
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(log_w[k])) continue;
    const double w = std::exp(log_w[k] - max_log_w) / sum_w;
    const Vector d = x[k] - means_[j] - shift;
    covariance += w * d * d.transpose();
  }
  Eigen::LLT<Matrix> llt(covariance);
  const Matrix information = covariance.inverse();
  if (llt.info() != Eigen::Success || !information.allFinite() ||
      !shift.allFinite()) {
    return Status::Error("ApplyMiss: target " + std::to_string(j) +
                         ": truncated covariance is not positive definite");
  }
  if (fresh) {
    memory.base_mean = base_mean;
    memory.base_information = base_information;
  }
  memory.views.push_back(std::move(would_detect));
  means_[j] += shift;
  information_[j] = 0.5 * (information + information.transpose());
  return Status::Ok();
}

template <class Observation>
Status TargetEifT<Observation>::Update(
    const std::vector<Observation>& observations) {
  constexpr int kMeas = Observation::kMeasurementDim;
  using Jacobian = Eigen::Matrix<double, kMeas, kDim>;
  using Innovation = Eigen::Matrix<double, kMeas, 1>;
  std::vector<Matrix> added(num_targets(), Matrix::Zero());
  std::vector<Vector> vector(num_targets(), Vector::Zero());
  std::vector<std::vector<int>> by_target(num_targets());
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
    by_target[o.target].push_back(static_cast<int>(k));
  }
  std::vector<Matrix> new_information = information_;
  std::vector<Vector> new_means = means_;
  if (options_.linearisation == EifLinearisation::kStatistical) {
    for (int j = 0; j < num_targets(); ++j) {
      for (int k : by_target[j]) {
        if (!FuseStatisticallyLinearised<Observation, kDim>(
                observations[k], &new_means[j], &new_information[j])) {
          return Status::Error("observation " + std::to_string(k) +
                               ": the statistically linearised update of "
                               "target " +
                               std::to_string(j) +
                               " is not finite or not positive definite");
        }
      }
    }
    information_ = std::move(new_information);
    means_ = std::move(new_means);
    ForgetMisses(by_target);
    return Status::Ok();
  }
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
  ForgetMisses(by_target);
  return Status::Ok();
}

template <class Observation>
void TargetEifT<Observation>::ForgetMisses(
    const std::vector<std::vector<int>>& observed) {
  for (int j = 0; j < num_targets(); ++j) {
    if (!observed[j].empty()) misses_[j].views.clear();
  }
}

template <class Observation>
typename TargetEifT<Observation>::Matrix TargetEifT<Observation>::Covariance(
    int j) const {
  return information_[j].inverse();
}

template class TargetEifT<BearingObservation>;
template class TargetEifT<CameraObservation>;

}  // namespace splam
