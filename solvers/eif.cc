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
// JacobianAndInnovation at `target`, or an error naming observation k where
// the model is singular there (the sensor on the target estimate).
template <class Observation, int kDim>
Status CheckedJacobianAndInnovation(
    const Observation& o, const Eigen::Matrix<double, kDim, 1>& target,
    size_t k, Eigen::Matrix<double, Observation::kMeasurementDim, kDim>* H,
    Eigen::Matrix<double, Observation::kMeasurementDim, 1>* innovation) {
  JacobianAndInnovation(o, target, H, innovation);
  if (!H->allFinite() || !innovation->allFinite() || H->squaredNorm() > 1e18) {
    return Status::Error("observation " + std::to_string(k) +
                         ": sensor is on the target estimate (the "
                         "measurement model is singular there)");
  }
  return Status::Ok();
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
  // exactly zero, so a miss that removes nothing moves nothing. Two
  // independent sets: the proposal's and the base's (Truncate), so the
  // mixture's halves do not share their Monte Carlo error.
  const int n = options_.miss_samples;
  std::mt19937_64 rng(20261217);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::vector<Vector>* units : {&miss_units_, &base_units_}) {
    units->resize(n);
    for (int k = 0; k < n / 2; ++k) {
      for (int d = 0; d < kDim; ++d) (*units)[k](d) = n01(rng);
      (*units)[n / 2 + k] = -(*units)[k];
    }
  }
}

template <class Observation>
Status TargetEifT<Observation>::Truncate(int j, const Vector& proposal_mean,
                                         const Matrix& proposal_covariance,
                                         const MissMemory& memory,
                                         const View* extra,
                                         bool* removes_something, Vector* mean,
                                         Matrix* information) const {
  // Samples from the defensive mixture q = (N(proposal) + N(base)) / 2,
  // weighted by base(x) / q(x) (at most 2: the base's tails, where the
  // truncated mass may lie far from the proposal, are sampled too) and by
  // zero where a view would have detected the target: the base truncated to
  // outside all of them. Where the base is the proposal, n samples of it.
  Eigen::LLT<Matrix> llt_P(proposal_covariance);
  const Matrix base_covariance = memory.base_information.inverse();
  Eigen::LLT<Matrix> llt_B(base_covariance);
  if (llt_P.info() != Eigen::Success || llt_B.info() != Eigen::Success) {
    *removes_something = true;  // not known: the error must be reported
    return Status::Error("ApplyMiss: target " + std::to_string(j) +
                         ": covariance is not positive definite");
  }
  const Matrix L_P = llt_P.matrixL();
  const Matrix L_B = llt_B.matrixL();
  const bool same = proposal_mean == memory.base_mean &&
                    proposal_covariance.isApprox(base_covariance, 1e-12);
  // log N(x) up to the shared constant, for both components.
  const double log_det_P = 2.0 * L_P.diagonal().array().log().sum();
  const double log_det_B = 2.0 * L_B.diagonal().array().log().sum();
  auto log_base = [&](const Vector& x) {
    const Vector e = x - memory.base_mean;
    return -0.5 * e.dot(memory.base_information * e) - 0.5 * log_det_B;
  };
  auto log_proposal = [&](const Vector& x) {
    const Vector v = L_P.template triangularView<Eigen::Lower>().solve(
        Vector(x - proposal_mean));
    return -0.5 * v.squaredNorm() - 0.5 * log_det_P;
  };
  const int units = static_cast<int>(miss_units_.size());
  const int n = same ? units : 2 * units;
  std::vector<Vector> x(n);
  std::vector<double> log_w(n, -std::numeric_limits<double>::infinity());
  *removes_something = false;
  double max_log_w = -std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    const Vector& u = k < units ? miss_units_[k] : base_units_[k - units];
    x[k] = k < units ? Vector(proposal_mean + L_P * u)
                     : Vector(memory.base_mean + L_B * u);
    const bool seen_now = extra != nullptr && (*extra)(x[k]);
    bool seen_before = false;
    for (const auto& view : memory.views) {
      if (view(x[k])) {
        seen_before = true;
        break;
      }
    }
    if (seen_now && !seen_before) *removes_something = true;
    if (seen_now || seen_before) continue;
    if (same) {
      log_w[k] = 0.0;
    } else {
      // base / ((proposal + base) / 2) = 2 / (1 + proposal / base).
      const double r = log_proposal(x[k]) - log_base(x[k]);
      log_w[k] = r > 0.0 ? std::log(2.0) - r - std::log1p(std::exp(-r))
                         : std::log(2.0) - std::log1p(std::exp(r));
    }
    max_log_w = std::max(max_log_w, log_w[k]);
  }
  double sum_w = 0.0, sum_w2 = 0.0;
  Vector sum = Vector::Zero();
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(log_w[k])) continue;
    const double w = std::exp(log_w[k] - max_log_w);
    sum_w += w;
    sum_w2 += w * w;
    sum += w * (x[k] - proposal_mean);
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
    const Vector d = x[k] - proposal_mean - shift;
    covariance += w * d * d.transpose();
  }
  Eigen::LLT<Matrix> llt(covariance);
  const Matrix inverse = covariance.inverse();
  if (llt.info() != Eigen::Success || !inverse.allFinite() ||
      !shift.allFinite()) {
    return Status::Error("ApplyMiss: target " + std::to_string(j) +
                         ": truncated covariance is not positive definite");
  }
  *mean = proposal_mean + shift;
  *information = 0.5 * (inverse + inverse.transpose());
  return Status::Ok();
}

template <class Observation>
Status TargetEifT<Observation>::ApplyMiss(int j, View would_detect) {
  if (j < 0 || j >= num_targets()) {
    return Status::Error("ApplyMiss: unknown target id " + std::to_string(j));
  }
  MissMemory& memory = misses_[j];
  if (memory.views.size() >= static_cast<size_t>(kMaxMissViews)) {
    memory.views.clear();  // the current belief becomes the base
  }
  MissMemory fresh;
  if (memory.views.empty()) {
    fresh.base_mean = means_[j];
    fresh.base_information = information_[j];
  }
  const MissMemory& base = memory.views.empty() ? fresh : memory;
  bool removes_something = false;
  Vector mean;
  Matrix information;
  const Status s = Truncate(j, means_[j], Covariance(j), base, &would_detect,
                            &removes_something, &mean, &information);
  if (!removes_something) return Status::Ok();  // the sensor looked elsewhere
  if (!s.ok()) return s;
  if (memory.views.empty()) {
    memory.base_mean = fresh.base_mean;
    memory.base_information = fresh.base_information;
  }
  memory.views.push_back(std::move(would_detect));
  means_[j] = mean;
  information_[j] = information;
  return Status::Ok();
}

template <class Observation>
Status TargetEifT<Observation>::Fuse(
    const std::vector<Observation>& observations, const std::vector<int>& ks,
    Vector* mean, Matrix* information) const {
  constexpr int kMeas = Observation::kMeasurementDim;
  if (options_.linearisation == EifLinearisation::kStatistical) {
    for (int k : ks) {
      if (!FuseStatisticallyLinearised<Observation, kDim>(observations[k], mean,
                                                          information)) {
        return Status::Error(
            "observation " + std::to_string(k) +
            ": the statistically linearised update of target " +
            std::to_string(observations[k].target) +
            " is not finite or not positive definite");
      }
    }
    return Status::Ok();
  }
  // Eq. 3.12: every observation of the step linearised at the same estimate.
  Matrix added = Matrix::Zero();
  Vector vector = Vector::Zero();
  for (int k : ks) {
    const Observation& o = observations[k];
    Eigen::Matrix<double, kMeas, kDim> H;
    Eigen::Matrix<double, kMeas, 1> innovation;
    const Status s = CheckedJacobianAndInnovation<Observation, kDim>(
        o, *mean, k, &H, &innovation);
    if (!s.ok()) return s;
    const double w = 1.0 / (o.sigma_rad * o.sigma_rad);
    added += w * H.transpose() * H;
    vector += w * H.transpose() * innovation;
  }
  const Matrix new_information = *information + added;
  Eigen::LLT<Matrix> llt(new_information);
  if (llt.info() != Eigen::Success || !new_information.allFinite()) {
    return Status::Error("target " +
                         std::to_string(observations[ks[0]].target) +
                         ": information lost positive definiteness");
  }
  *mean += llt.solve(vector);
  *information = new_information;
  return Status::Ok();
}

template <class Observation>
Status TargetEifT<Observation>::Update(
    const std::vector<Observation>& observations) {
  constexpr int kMeas = Observation::kMeasurementDim;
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
    // Validated at the current estimate before anything changes (Fuse
    // checks again where it linearises, at the base for a missed target).
    Eigen::Matrix<double, kMeas, kDim> H;
    Eigen::Matrix<double, kMeas, 1> innovation;
    const Status s = CheckedJacobianAndInnovation<Observation, kDim>(
        o, means_[o.target], k, &H, &innovation);
    if (!s.ok()) return s;
    by_target[o.target].push_back(static_cast<int>(k));
  }
  std::vector<Matrix> new_information = information_;
  std::vector<Vector> new_means = means_;
  for (int j = 0; j < num_targets(); ++j) {
    if (by_target[j].empty()) continue;
    const Status s =
        Fuse(observations, by_target[j], &new_means[j], &new_information[j]);
    if (!s.ok()) return s;
  }
  // A target missed since its base: the detections fused into the base, the
  // result truncated by the views again (the update of the truncated belief
  // is the proposal). Where that fails (the detection contradicts the
  // misses) the plain update stands and the misses are forgotten.
  std::vector<MissMemory> new_bases(num_targets());
  std::vector<bool> keep_views(num_targets(), false);
  for (int j = 0; j < num_targets(); ++j) {
    if (by_target[j].empty() || misses_[j].views.empty()) continue;
    MissMemory& base = new_bases[j];
    base.base_mean = misses_[j].base_mean;
    base.base_information = misses_[j].base_information;
    if (!Fuse(observations, by_target[j], &base.base_mean,
              &base.base_information)
             .ok()) {
      continue;
    }
    // The views are borrowed for the truncation, then handed back.
    base.views.swap(misses_[j].views);
    bool unused = false;
    Vector mean;
    Matrix information;
    const Status s = Truncate(j, new_means[j], new_information[j].inverse(),
                              base, nullptr, &unused, &mean, &information);
    base.views.swap(misses_[j].views);
    if (!s.ok()) continue;
    new_means[j] = mean;
    new_information[j] = information;
    keep_views[j] = true;
  }
  information_ = std::move(new_information);
  means_ = std::move(new_means);
  for (int j = 0; j < num_targets(); ++j) {
    if (by_target[j].empty()) continue;
    if (keep_views[j]) {
      misses_[j].base_mean = new_bases[j].base_mean;
      misses_[j].base_information = new_bases[j].base_information;
    } else {
      misses_[j].views.clear();
    }
  }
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
