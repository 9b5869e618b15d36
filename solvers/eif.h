// Extended information filter for stationary point targets observed with
// bearing-only sensors at known poses (thesis 3.4, eq. 3.12-3.13).
//
// At each time step every robot's bearings are fused at once:
//   I_j    <- I_j + sum_n H_jn^T R_n^-1 H_jn
//   lambda <- lambda + I_j^-1 sum_n H_jn^T R_n^-1 wrap(z_jn - h(x_n, lambda))
// with H_jn = d h / d lambda at (x_n, lambda before the update). There is no
// prediction: targets do not move.
//
// Statistically linearised update (EifLinearisation::kStatistical): each
// observation is fused in turn with H and an added linearisation-error
// covariance Omega fitted over a 3^n-point Gauss-Hermite grid of the
// current belief (x_i = lambda + L u_i, P = L L^T, u_i in {-sqrt 3, 0,
// sqrt 3}^n, weights products of 1/6, 2/3, 1/6):
//   H = P_xz^T P^-1,  Omega = P_zz - H P H^T,
//   I_j <- I_j + H^T (R + Omega)^-1 H,
//   lambda <- lambda + I_j^-1 H^T (R + Omega)^-1 wrap(z - z_bar)
// (statistical linear regression, as in the unscented / cubature filters in
// information form). Where h is nearly linear over the belief's spread it
// is the standard update; where it is not (the UAV camera's elevation near
// the footprint centre, a cone |u|, and its azimuth near nadir) Omega
// discounts the measurement instead of trusting a tangent that is wrong a
// sigma away (README, UAV scenario: one update with the scenario's prior,
// NEES per dof 1.2-1.8 banked and 13-3500 in level flight with the
// standard update, 0.9-1.3 with this one;
// benchmarks/uav_eif_nees_driver).
//
// One filter, two measurement models:
//   TargetEif     2D targets, one bearing (factors/bearing_factor.h
//                 ObserveBearing, eq. 3.28; Jacobian by autodiff);
//   UavTargetEif  3D targets, azimuth + elevation of a UAV's downward camera
//                 (factors/uav_camera.h ObserveUavCamera, eq. 3.35-3.36).
//
// Negative information (ApplyMiss): a sensor that would have detected the
// target wherever would_detect(x) holds, and did not. The belief becomes the
// Gaussian with the moments of the base belief N(mean_b, P_b) truncated to
// where none of the views missed since the base would detect it. The base is
// the belief before the first of those misses with every later detection
// fused into it (so the belief is prior x detections x misses, whatever
// their order); after 32 views the current belief becomes the base. The
// moments are estimated by importance sampling on 2 x `miss_samples` fixed
// antithetic standard-normal samples of the defensive mixture (q + N_b) / 2
// of a proposal q (the current belief for a miss, the current belief
// updated by the detection for a detection) and the base, weights
// N_b / (q + N_b) * 2 <= 2: the base's tails are sampled too (q alone left
// 100 UAV missions at D = 1 over-confident, ANEES 1.24 per dof against
// 1.07 with the mixture). A footprint missed again
// (a loitering or circling sensor) thus adds nothing, before or after a
// detection, where re-truncating the moment-matched Gaussian would count it
// again (100 fixed-bank UAV missions, mean NEES for 9 dof: 10.71 that way,
// 10.13 forgetting the misses at each detection, 9.92 keeping them, 9.62
// with detections alone).
// Where detection depends on where the target
// really is and the planner points the sensor at the estimate, ignoring the
// misses is a selection effect that leaves the filter over-confident: 100 UAV
// missions gave ANEES 1.163 per dof with detections alone and 0.984 with the
// misses (README, UAV scenario), and the exact posterior on detections alone
// (importance sampling) 1.154, so the misses and not the linearisation were
// the cause.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

struct BearingObservation {
  static constexpr int kTargetDim = 2;
  static constexpr int kMeasurementDim = 1;
  int target = -1;
  Eigen::Vector3d sensor_pose =
      Eigen::Vector3d::Zero();  ///< T_w_s (x, y, theta)
  double bearing_rad = 0.0;     ///< in the sensor frame
  double sigma_rad = 0.0;
};

/// A UAV camera measurement (eq. 3.35): azimuth and elevation, both with
/// standard deviation sigma_rad.
struct CameraObservation {
  static constexpr int kTargetDim = 3;
  static constexpr int kMeasurementDim = 2;
  int target = -1;
  /// (x, y, z, roll, pitch, yaw) [m, rad], factors/uav_camera.h.
  Eigen::Matrix<double, 6, 1> sensor_state =
      Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Vector2d z = Eigen::Vector2d::Zero();  ///< (azimuth, elevation)
  double sigma_rad = 0.0;
};

enum class EifLinearisation {
  kAtEstimate,   ///< H at the estimate, all of a step at once (eq. 3.12)
  kStatistical,  ///< statistically linearised, one observation at a time
};

struct EifOptions {
  EifLinearisation linearisation = EifLinearisation::kAtEstimate;
  /// Samples per mixture component for ApplyMiss's truncated moments (even,
  /// >= 100; one component where the base is the proposal). With 2000 the
  /// Monte Carlo error of the new mean is about 2 % of a sigma where little
  /// is truncated, more where little is left.
  int miss_samples = 2000;

  bool IsValid(std::string* error) const;
};

/// The filter over targets of `Observation::kTargetDim` dimensions.
template <class Observation>
class TargetEifT {
 public:
  static constexpr int kDim = Observation::kTargetDim;
  using Vector = Eigen::Matrix<double, kDim, 1>;
  using Matrix = Eigen::Matrix<double, kDim, kDim>;

  /// `options` must be valid (IsValid; CHECKed).
  explicit TargetEifT(const EifOptions& options = {});

  /// Adds a target with a prior (mean [m], information [1/m^2], SPD).
  Status AddTarget(const Vector& mean, const Matrix& information, int* id);

  /// One time step (eq. 3.12). All observations are validated first (known
  /// target, finite values, sigma > 0, a finite Jacobian: not at the
  /// model's singularity); on error the estimate is unchanged. A target
  /// with misses kept: the observations are fused into the base too and the
  /// belief is the base truncated by the views again; where that fails (too
  /// few samples left: the detection contradicts the misses) the plain
  /// update stands and the views are dropped.
  Status Update(const std::vector<Observation>& observations);

  /// A miss (negative information): the sensor would have detected target
  /// `j` wherever would_detect(x) is true, and did not. Replaces the target's
  /// Gaussian by the moments of the base belief truncated to where neither
  /// this nor any view kept would detect it (file comment). would_detect is
  /// kept until 32 views have gathered (or a detection contradicts the
  /// views), so what it captures must outlive that; capture by value. Leaves
  /// the belief unchanged, returning Ok, when no sample that an earlier miss
  /// did not already exclude is detectable (the sensor looked elsewhere, or at
  /// the same place again). Errors, estimate unchanged: unknown id; an
  /// effective sample size below 1 % after the truncation (the miss contradicts
  /// the belief: a detection model or data association problem); truncated
  /// moments that are not finite or not positive definite.
  using View = std::function<bool(const Vector&)>;
  Status ApplyMiss(int j, View would_detect);

  int num_targets() const { return static_cast<int>(means_.size()); }
  const Vector& mean(int j) const { return means_[j]; }
  const Matrix& information(int j) const { return information_[j]; }
  Matrix Covariance(int j) const;

 private:
  EifOptions options_;
  /// Per target: the belief before the first view kept, with the
  /// detections since fused in (the base), and the views missed since (at
  /// most kMaxMissViews; then the current belief becomes the base).
  struct MissMemory {
    Vector base_mean = Vector::Zero();
    Matrix base_information = Matrix::Identity();
    std::vector<View> views;
  };
  static constexpr int kMaxMissViews = 32;
  /// The moments of memory's base truncated to outside its views and
  /// `extra` (if not null), by importance sampling from the proposal
  /// mixture of N(proposal_mean, proposal_covariance) and the base, on
  /// miss_units_ and base_units_.
  /// *removes_something: a sample no view of memory's excludes is in extra.
  Status Truncate(int j, const Vector& proposal_mean,
                  const Matrix& proposal_covariance, const MissMemory& memory,
                  const View* extra, bool* removes_something, Vector* mean,
                  Matrix* information) const;
  /// Fuses observations[k], k in ks (all of one target), into mean and
  /// information, by options_.linearisation.
  Status Fuse(const std::vector<Observation>& observations,
              const std::vector<int>& ks, Vector* mean,
              Matrix* information) const;

  std::vector<Vector> miss_units_;  ///< ApplyMiss's standard-normal samples
  std::vector<Vector> base_units_;  ///< the same, for the base's half
  std::vector<MissMemory> misses_;
  std::vector<Vector> means_;
  std::vector<Matrix> information_;
};

using TargetEif = TargetEifT<BearingObservation>;
using UavTargetEif = TargetEifT<CameraObservation>;

extern template class TargetEifT<BearingObservation>;
extern template class TargetEifT<CameraObservation>;

/// d h / d target and the innovation wrap(z - h) of one bearing at `target`.
void BearingJacobianAndInnovation(const BearingObservation& observation,
                                  const Eigen::Vector2d& target,
                                  Eigen::Matrix<double, 1, 2>* H,
                                  double* innovation);

/// The same for a camera measurement (analytic Jacobian of eq. 3.35).
void CameraJacobianAndInnovation(const CameraObservation& observation,
                                 const Eigen::Vector3d& target,
                                 Eigen::Matrix<double, 2, 3>* H,
                                 Eigen::Vector2d* innovation);

}  // namespace splam
