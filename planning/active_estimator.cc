#include "planning/active_estimator.h"

#include <cmath>
#include <utility>

#include "factors/angle.h"
#include "factors/noise.h"

namespace splam {
namespace {

class EkfActiveEstimator : public ActiveEstimator {
 public:
  explicit EkfActiveEstimator(const EkfOptions& options) : ekf_(options) {}

  Status Initialize(const Eigen::Vector3d& T_w_start) override {
    Status s = ekf_.Initialize(T_w_start, Eigen::Matrix3d::Zero());
    ids_.clear();
    return s;
  }
  Status Observe(const std::vector<EkfObservation>& observations) override {
    Status s = ekf_.Update(observations);
    ids_ = ekf_.FeatureIds();
    return s;
  }
  Status Step(const UnicycleControl& measured,
              const std::vector<EkfObservation>& observations) override {
    Status s = ekf_.Predict(measured);
    if (!s.ok()) return s;
    return Observe(observations);
  }
  const Eigen::VectorXd& mean() const override { return ekf_.mean(); }
  const Eigen::MatrixXd& covariance() const override {
    return ekf_.covariance();
  }
  const std::vector<LandmarkId>& feature_ids() const override { return ids_; }

 private:
  Ekf ekf_;
  std::vector<LandmarkId> ids_;
};

class SmootherActiveEstimator : public ActiveEstimator {
 public:
  explicit SmootherActiveEstimator(const ActiveEstimatorOptions& options)
      : options_(options), smoother_(options.smoother) {}

  Status Initialize(const Eigen::Vector3d& T_w_start) override {
    if (smoother_.num_poses() > 0) {
      return Status::Error("smoother estimator: already initialised");
    }
    // The first pose is the gauge anchor (held constant, zero covariance).
    Status s = smoother_.AddPose(0, T_w_start);
    if (!s.ok()) return s;
    current_ = 0;
    return RefreshBelief();
  }

  Status Observe(const std::vector<EkfObservation>& observations) override {
    for (const EkfObservation& o : observations) {
      if (o.kind != EdgeKind::kRangeBearing) {
        return Status::Error(
            "smoother estimator: only range-bearing observations are "
            "supported (landmark " +
            std::to_string(o.landmark) + ")");
      }
    }
    // Everything is checked before anything is added: a bad observation
    // leaves the problem as it was.
    for (const EkfObservation& o : observations) {
      Eigen::Matrix2d information;
      Status s = InvertCovariance(o.covariance, &information);
      if (s.ok() && !o.z.allFinite()) {
        s = Status::Error("measurement is not finite");
      }
      if (!s.ok()) {
        return Status::Error("smoother estimator: pose " +
                             std::to_string(current_) + ", landmark " +
                             std::to_string(o.landmark) + ": " + s.message());
      }
    }
    for (const EkfObservation& o : observations) {
      const bool restart = smoother_.IsLandmarkMarginalised(o.landmark);
      if (!smoother_.HasLandmark(o.landmark) || restart) {
        Status s = smoother_.AddLandmark(o.landmark, LandmarkKind::kPoint);
        if (!s.ok()) return s;
        if (!restart) order_.push_back(o.landmark);
      }
      Eigen::Matrix2d information;
      InvertCovariance(o.covariance, &information);
      Status s = smoother_.AddRangeBearing(current_, o.landmark, o.z(0), o.z(1),
                                           information);
      if (!s.ok()) return s;
    }
    const UpdateSummary u = smoother_.Update();
    if (u.kind != UpdateSummary::Kind::kNothing &&
        u.kind != UpdateSummary::Kind::kComposed) {
      const SolveSummary& solve =
          u.kind == UpdateSummary::Kind::kFull ? u.full : u.window;
      if (!solve.usable) {
        return Status::Error("smoother estimator: pose " +
                             std::to_string(current_) +
                             ": solve failed: " + solve.message);
      }
    }
    Status s = ApplyMarginalizationPolicy(options_.marginalization,
                                          static_cast<int>(current_), u,
                                          &smoother_, &marginalisation_);
    if (!s.ok()) return s;
    return RefreshBelief();
  }

  Status Step(const UnicycleControl& measured,
              const std::vector<EkfObservation>& observations) override {
    if (!std::isfinite(measured.v_mps) ||
        !std::isfinite(measured.omega_radps) || !(measured.dt_s > 0.0)) {
      return Status::Error("smoother estimator: pose " +
                           std::to_string(current_) +
                           ": control must be finite with dt > 0");
    }
    const RelativePoseWithCovariance odometry =
        IntegrateOdometry({measured}, options_.motion_noise);
    const Eigen::Matrix3d information = RelativePoseFactorInformation(odometry);
    const Eigen::Vector3d& pose = mean_.head<3>();
    const Eigen::Vector3d guess = UnicycleStep<double>(
        pose, measured.v_mps, measured.omega_radps, measured.dt_s);
    const PoseId next = current_ + 1;
    Status s = smoother_.AddPose(next, guess);
    if (s.ok()) {
      s = smoother_.AddRelativePose(current_, next, odometry.T_a_b,
                                    information);
    }
    if (!s.ok()) return Status::Error("odometry: " + s.message());
    current_ = next;
    return Observe(observations);
  }

  const Eigen::VectorXd& mean() const override { return mean_; }
  const Eigen::MatrixXd& covariance() const override { return covariance_; }
  const std::vector<LandmarkId>& feature_ids() const override { return ids_; }

 private:
  static Status InvertCovariance(const Eigen::Matrix2d& R,
                                 Eigen::Matrix2d* information) {
    Status s = ValidateSpd<2>(R, "observation covariance");
    if (!s.ok()) return s;
    *information = R.inverse();
    return Status::Ok();
  }

  // Newest pose + every feature in the problem, their joint marginal
  // covariance. On error the previous belief stays.
  Status RefreshBelief() {
    std::vector<LandmarkId> ids;
    for (LandmarkId id : order_) {
      if (!smoother_.IsLandmarkMarginalised(id)) ids.push_back(id);
    }
    Eigen::MatrixXd covariance;
    Status s = smoother_.MarginalCovariance({current_}, ids, &covariance);
    if (!s.ok()) {
      return Status::Error("smoother estimator: pose " +
                           std::to_string(current_) +
                           ": marginal covariance: " + s.message());
    }
    Eigen::VectorXd mean(3 + 2 * ids.size());
    mean.head<3>() = smoother_.Pose(current_);
    mean(2) = WrapAngle(mean(2));
    for (size_t j = 0; j < ids.size(); ++j) {
      mean.segment<2>(3 + 2 * j) = smoother_.Landmark(ids[j]);
    }
    mean_ = std::move(mean);
    covariance_ = std::move(covariance);
    ids_ = std::move(ids);
    return Status::Ok();
  }

  ActiveEstimatorOptions options_;
  Smoother smoother_;
  PoseId current_ = 0;
  std::vector<LandmarkId> order_;  // every feature, in first-seen order
  std::vector<LandmarkId> ids_;    // the belief's features
  Eigen::VectorXd mean_ = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd covariance_ = Eigen::MatrixXd::Zero(3, 3);
  RunSummary marginalisation_;
};

}  // namespace

const char* ActiveEstimatorNames() { return "ekf, smoother"; }

Status CreateActiveEstimator(const ActiveEstimatorOptions& options,
                             std::unique_ptr<ActiveEstimator>* estimator) {
  std::string error;
  if (options.name == "ekf") {
    EkfOptions ekf;
    ekf.motion_noise = options.motion_noise;
    ekf.known_association = true;
    if (!ekf.IsValid(&error)) return Status::Error("ekf: " + error);
    *estimator = std::make_unique<EkfActiveEstimator>(ekf);
    return Status::Ok();
  }
  if (options.name == "smoother") {
    if (!options.smoother.IsValid(&error)) {
      return Status::Error("smoother: " + error);
    }
    if (!options.marginalization.IsValid(&error)) {
      return Status::Error("marginalisation: " + error);
    }
    *estimator = std::make_unique<SmootherActiveEstimator>(options);
    return Status::Ok();
  }
  return Status::Error("unknown estimator '" + options.name +
                       "' (known: " + ActiveEstimatorNames() + ")");
}

}  // namespace splam
