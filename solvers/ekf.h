// EKF-SLAM over the robot pose and a growing set of 2-D features (thesis
// section 4.3.2 for points, 5.4 for lines, eq. 5.22-5.37).
//
// State (eq. 5.22): zeta = [x, y, theta, f_1, ..., f_J], f_j = (x, y) [m] of a
// point or (alpha [rad], d [m]) of a line, all in the world frame; P its
// covariance. Feature models come from factors/ and nowhere else
// (ARCHITECTURE rule 1):
//   kPoint         robot-frame (x, y):   ObservePoint / TransformPoint
//   kRangeBearing  (range, bearing):     ObserveRangeBearing /
//   RangeBearingToWorld kLine          robot-frame (alpha, d): ObserveLine /
//   LineToWorld
// Their Jacobians are taken by automatic differentiation (ceres::Jet) of those
// same templated functions. Angles in innovations are wrapped (WrapAngle).
//
// Prediction (eq. 5.23-5.26), per control step with UnicycleStep:
//   P_rr <- F P_rr F^T + G P_w G^T (+ Q = q I dt only while moving, eq. 5.21)
//   P_rf <- F P_rf
// or, for data that come as relative poses (g2o / Victoria Park odometry),
// x <- Compose(x, Compose(T_ab, e)), e ~ N(0, information^-1).
//
// Update (eq. 5.27-5.37): every observation of a scan is associated (nearest
// neighbour inside the chi-square gate, exclusive within the scan, or known
// association), then ALL associated observations update the state in one
// batch with the Joseph form
//   P <- (I - K H) P (I - K H)^T + K R K^T,  then P <- (P + P^T) / 2,
// evaluated in O(N^2 m) using the sparsity of H (m = rows of the batch). New
// features are then initialised from the updated pose with the inverse model
// and its Jacobians (eq. 5.31-5.33):
//   f = g(x, z),  P_ff = G_x P_rr G_x^T + G_z R G_z^T,  P_f* = G_x P_r*.
//
// Errors (bad input, never a crash, never a half-applied step): NaN/Inf in a
// control or measurement, non-SPD covariances, dt <= 0, an unknown edge kind.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"
#include "frontend/data_association.h"

namespace splam {

struct EkfOptions {
  /// Control noise P_w and stabilising noise q (eq. 5.20, 5.21).
  UnicycleNoise motion_noise;
  /// Known association: observations carry the true landmark id. Otherwise
  /// nearest neighbour inside the gate (exclusive within one scan).
  bool known_association = true;
  AssociationOptions association;
  bool IsValid(std::string* error) const;
};

/// One feature measurement in the robot frame.
struct EkfObservation {
  EdgeKind kind = EdgeKind::kRangeBearing;  ///< kPoint, kRangeBearing, kLine.
  Eigen::Vector2d z = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();  ///< R (SPD).
  /// The true landmark id (required with known association; ignored else).
  LandmarkId landmark = -1;
};

struct EkfUpdateSummary {
  int observations = 0;
  int associated = 0;
  int new_features = 0;
  int dropped = 0;  ///< ambiguous under exclusive NN association.
  /// Normalised innovation squared of the batch, mu^T S^-1 mu, and its DOF.
  double nis = 0.0;
  int nis_dof = 0;
  /// Per observation: the landmark id it was associated to or created as.
  std::vector<LandmarkId> landmark_of_observation;
};

class Ekf {
 public:
  explicit Ekf(EkfOptions options = EkfOptions());

  /// Starts (or restarts) with the pose and its covariance (SPD or zero).
  Status Initialize(const Eigen::Vector3d& T_w_r,
                    const Eigen::Matrix3d& covariance);

  /// One control step (eq. 5.19-5.26). Errors: NaN/Inf, dt <= 0.
  Status Predict(const UnicycleControl& control);
  /// An odometry measurement T_ab with the information of its error in
  /// frame b (the convention of RelativePoseFactor / Graph edges).
  Status PredictRelative(const Eigen::Vector3d& T_ab,
                         const Eigen::Matrix3d& information);

  /// Associates and applies the observations of one scan (eq. 5.27-5.37).
  /// On error nothing changes.
  Status Update(const std::vector<EkfObservation>& observations,
                EkfUpdateSummary* summary = nullptr);

  Eigen::Vector3d Pose() const { return mean_.head<3>(); }
  Eigen::Matrix3d PoseCovariance() const {
    return covariance_.topLeftCorner<3, 3>();
  }
  int NumFeatures() const { return static_cast<int>(features_.size()); }
  /// Feature ids in state order.
  std::vector<LandmarkId> FeatureIds() const;
  bool HasFeature(LandmarkId id) const { return index_.count(id) > 0; }
  /// CHECK-fails on unknown ids (use HasFeature).
  Eigen::Vector2d Feature(LandmarkId id) const;
  Eigen::Matrix2d FeatureCovariance(LandmarkId id) const;
  LandmarkKind FeatureKind(LandmarkId id) const;
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::MatrixXd& covariance() const { return covariance_; }
  int StateDim() const { return static_cast<int>(mean_.size()); }

  /// The robot-frame prediction h(x, f) of feature `id` for `kind`, its
  /// Jacobians, and the innovation covariance S = H P H^T + R.
  Status Predicted(LandmarkId id, EdgeKind kind, const Eigen::Matrix2d& R,
                   Eigen::Vector2d* z_hat, Eigen::Matrix2d* S) const;

 private:
  struct FeatureSlot {
    LandmarkId id;
    LandmarkKind kind;
  };
  int Offset(int feature_index) const { return 3 + 2 * feature_index; }
  void Linearise(int feature_index, EdgeKind kind, Eigen::Vector2d* z_hat,
                 Eigen::Matrix<double, 2, 3>* H_pose,
                 Eigen::Matrix2d* H_feature) const;
  Eigen::Matrix2d InnovationCovariance(
      int feature_index, const Eigen::Matrix<double, 2, 3>& H_pose,
      const Eigen::Matrix2d& H_feature, const Eigen::Matrix2d& R) const;
  void AddFeature(LandmarkId id, const EkfObservation& obs);
  void Normalise();

  EkfOptions options_;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd covariance_;
  std::vector<FeatureSlot> features_;
  std::map<LandmarkId, int> index_;
  LandmarkId next_new_id_ = 0;  ///< ids for features created by NN.
};

/// The innovation z - z_hat of a measurement of `kind`, angles wrapped.
Eigen::Vector2d MeasurementInnovation(EdgeKind kind, const Eigen::Vector2d& z,
                                      const Eigen::Vector2d& z_hat);

/// z_hat = h(pose, feature) of a feature measurement of `kind` (point,
/// range-bearing or line: the templated models of factors/) and its Jacobians
/// by autodiff. The EKF's linearisation, shared with the smoother's
/// nearest-neighbour association (solvers/smoother_association.h). `kind`
/// must be a feature kind.
Eigen::Vector2d LineariseFeatureObservation(EdgeKind kind,
                                            const Eigen::Vector3d& pose,
                                            const Eigen::Vector2d& feature,
                                            Eigen::Matrix<double, 2, 3>* H_pose,
                                            Eigen::Matrix2d* H_feature);

}  // namespace splam
