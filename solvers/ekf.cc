#include "solvers/ekf.h"

#include <ceres/jet.h>
#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "factors/line_factor.h"
#include "factors/noise.h"
#include "factors/point_factor.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

using Jet5 = ceres::Jet<double, 5>;
using Jet6 = ceres::Jet<double, 6>;

bool IsFeatureKind(EdgeKind kind) {
  return kind == EdgeKind::kPoint || kind == EdgeKind::kRangeBearing ||
         kind == EdgeKind::kLine;
}

LandmarkKind KindOf(EdgeKind kind) {
  return kind == EdgeKind::kLine ? LandmarkKind::kLine : LandmarkKind::kPoint;
}

const char* EdgeKindName(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::kPoint:
      return "point";
    case EdgeKind::kRangeBearing:
      return "range-bearing";
    case EdgeKind::kLine:
      return "line";
    default:
      return "non-feature";
  }
}

// h(x, f) of the models in factors/, one templated dispatch.
template <typename T>
Vector2<T> Observe(EdgeKind kind, const Vector3<T>& pose, const Vector2<T>& f) {
  switch (kind) {
    case EdgeKind::kPoint:
      return ObservePoint(pose, f);
    case EdgeKind::kRangeBearing:
      return ObserveRangeBearing(pose, f);
    default:
      return ObserveLine(pose, f);
  }
}

// g(x, z): the inverse models in factors/.
template <typename T>
Vector2<T> InverseObserve(EdgeKind kind, const Vector3<T>& pose,
                          const Vector2<T>& z) {
  switch (kind) {
    case EdgeKind::kPoint:
      return TransformPoint(pose, z);
    case EdgeKind::kRangeBearing:
      return RangeBearingToWorld(pose, z(0), z(1));
    default:
      return LineToWorld(pose, z);
  }
}

// Value and 2x5 Jacobian of fn(pose, v) (v 2-D) by forward-mode autodiff.
template <typename Fn>
Eigen::Vector2d Differentiate(const Fn& fn, const Eigen::Vector3d& pose,
                              const Eigen::Vector2d& v,
                              Eigen::Matrix<double, 2, 3>* d_pose,
                              Eigen::Matrix2d* d_v) {
  Vector3<Jet5> pj;
  Vector2<Jet5> vj;
  for (int i = 0; i < 3; ++i) pj(i) = Jet5(pose(i), i);
  for (int i = 0; i < 2; ++i) vj(i) = Jet5(v(i), 3 + i);
  const Vector2<Jet5> out = fn(pj, vj);
  Eigen::Vector2d value;
  for (int r = 0; r < 2; ++r) {
    value(r) = out(r).a;
    d_pose->row(r) = out(r).v.head<3>().transpose();
    d_v->row(r) = out(r).v.tail<2>().transpose();
  }
  return value;
}

Status ValidCovariance(const Eigen::Matrix2d& R) {
  return ValidateSpd<2>(R, "measurement covariance");
}

}  // namespace

Eigen::Vector2d MeasurementInnovation(EdgeKind kind, const Eigen::Vector2d& z,
                                      const Eigen::Vector2d& z_hat) {
  Eigen::Vector2d nu = z - z_hat;
  if (kind == EdgeKind::kRangeBearing) nu(1) = WrapAngle(nu(1));
  if (kind == EdgeKind::kLine) nu(0) = WrapAngle(nu(0));
  return nu;
}

bool EkfOptions::IsValid(std::string* error) const {
  const UnicycleNoise& n = motion_noise;
  if (!(std::isfinite(n.sigma_v_mps) && n.sigma_v_mps >= 0 &&
        std::isfinite(n.sigma_omega_radps) && n.sigma_omega_radps >= 0 &&
        std::isfinite(n.stabilising_noise_per_s) &&
        n.stabilising_noise_per_s >= 0)) {
    *error = "motion noise must be finite and non-negative";
    return false;
  }
  return association.IsValid(error);
}

Ekf::Ekf(EkfOptions options) : options_(options) {
  mean_ = Eigen::VectorXd::Zero(3);
  covariance_ = Eigen::MatrixXd::Zero(3, 3);
}

Status Ekf::Initialize(const Eigen::Vector3d& T_w_r,
                       const Eigen::Matrix3d& covariance) {
  std::string error;
  if (!options_.IsValid(&error)) return Status::Error("EkfOptions: " + error);
  if (!T_w_r.allFinite()) return Status::Error("initial pose is not finite");
  // Positive semi-definite is enough here: a component known exactly (the
  // gauge of a smoother, a heading held fixed) has zero variance.
  if (!covariance.allFinite() ||
      (covariance - covariance.transpose()).cwiseAbs().maxCoeff() >
          1e-12 * (1.0 + covariance.cwiseAbs().maxCoeff()) ||
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(covariance)
              .eigenvalues()
              .minCoeff() < -1e-12 * (1.0 + covariance.cwiseAbs().maxCoeff())) {
    return Status::Error(
        "initial pose covariance must be finite, symmetric and positive "
        "semi-definite");
  }
  mean_ = T_w_r;
  mean_(2) = WrapAngle(mean_(2));
  covariance_ = covariance;
  features_.clear();
  index_.clear();
  next_new_id_ = 0;
  return Status::Ok();
}

Status Ekf::Predict(const UnicycleControl& u) {
  if (!(std::isfinite(u.v_mps) && std::isfinite(u.omega_radps) &&
        std::isfinite(u.dt_s) && u.dt_s > 0.0)) {
    return Status::Error("control must be finite with dt > 0");
  }
  Eigen::Matrix3d F;
  Eigen::Matrix<double, 3, 2> G;
  const Eigen::Vector3d pose = mean_.head<3>();
  Eigen::Vector3d next =
      UnicycleStep<double>(pose, u.v_mps, u.omega_radps, u.dt_s, &F, &G);
  next(2) = WrapAngle(next(2));
  const UnicycleNoise& n = options_.motion_noise;
  const Eigen::Matrix2d Pw =
      Eigen::Vector2d(n.sigma_v_mps * n.sigma_v_mps,
                      n.sigma_omega_radps * n.sigma_omega_radps)
          .asDiagonal();
  const int N = StateDim();
  const Eigen::Matrix3d Prr = covariance_.topLeftCorner<3, 3>();
  Eigen::Matrix3d Prr_new = F * Prr * F.transpose() + G * Pw * G.transpose();
  // Eq. 5.21: Q only while moving, else a stationary, feature-less robot's
  // covariance would grow without bound.
  if (u.IsMoving()) {
    Prr_new += n.stabilising_noise_per_s * u.dt_s * Eigen::Matrix3d::Identity();
  }
  if (N > 3) {
    const Eigen::MatrixXd Prf = F * covariance_.topRightCorner(3, N - 3);
    covariance_.topRightCorner(3, N - 3) = Prf;
    covariance_.bottomLeftCorner(N - 3, 3) = Prf.transpose();
  }
  covariance_.topLeftCorner<3, 3>() = 0.5 * (Prr_new + Prr_new.transpose());
  mean_.head<3>() = next;
  return Status::Ok();
}

Status Ekf::PredictRelative(const Eigen::Vector3d& T_ab,
                            const Eigen::Matrix3d& information) {
  if (!T_ab.allFinite()) return Status::Error("odometry is not finite");
  Status s = ValidateSpd<3>(information, "odometry information");
  if (!s.ok()) return s;
  Eigen::Matrix3d Lambda = information.inverse();
  Lambda = 0.5 * (Lambda + Lambda.transpose());
  // x_b = Compose(x_a, Compose(T_ab, e)), Jacobians in x_a and e at e = 0.
  Vector3<Jet6> xa, e;
  for (int i = 0; i < 3; ++i) {
    xa(i) = Jet6(mean_(i), i);
    e(i) = Jet6(0.0, 3 + i);
  }
  const Vector3<Jet6> Tab(Jet6(T_ab(0)), Jet6(T_ab(1)), Jet6(T_ab(2)));
  const Vector3<Jet6> xb = Compose(xa, Compose(Tab, e));
  Eigen::Matrix3d F, G;
  Eigen::Vector3d next;
  for (int r = 0; r < 3; ++r) {
    next(r) = xb(r).a;
    F.row(r) = xb(r).v.head<3>().transpose();
    G.row(r) = xb(r).v.tail<3>().transpose();
  }
  const int N = StateDim();
  const Eigen::Matrix3d Prr = covariance_.topLeftCorner<3, 3>();
  const Eigen::Matrix3d Prr_new =
      F * Prr * F.transpose() + G * Lambda * G.transpose();
  if (N > 3) {
    const Eigen::MatrixXd Prf = F * covariance_.topRightCorner(3, N - 3);
    covariance_.topRightCorner(3, N - 3) = Prf;
    covariance_.bottomLeftCorner(N - 3, 3) = Prf.transpose();
  }
  covariance_.topLeftCorner<3, 3>() = 0.5 * (Prr_new + Prr_new.transpose());
  mean_.head<3>() = next;
  return Status::Ok();
}

Eigen::Vector2d LineariseFeatureObservation(EdgeKind kind,
                                            const Eigen::Vector3d& pose,
                                            const Eigen::Vector2d& feature,
                                            Eigen::Matrix<double, 2, 3>* H_pose,
                                            Eigen::Matrix2d* H_feature) {
  return Differentiate(
      [kind](const Vector3<Jet5>& p, const Vector2<Jet5>& f) {
        return Observe(kind, p, f);
      },
      pose, feature, H_pose, H_feature);
}

void Ekf::Linearise(int j, EdgeKind kind, Eigen::Vector2d* z_hat,
                    Eigen::Matrix<double, 2, 3>* H_pose,
                    Eigen::Matrix2d* H_feature) const {
  *z_hat = LineariseFeatureObservation(
      kind, mean_.head<3>(), mean_.segment<2>(Offset(j)), H_pose, H_feature);
}

Eigen::Matrix2d Ekf::InnovationCovariance(int j,
                                          const Eigen::Matrix<double, 2, 3>& Hp,
                                          const Eigen::Matrix2d& Hf,
                                          const Eigen::Matrix2d& R) const {
  const int o = Offset(j);
  const Eigen::Matrix3d Prr = covariance_.topLeftCorner<3, 3>();
  const Eigen::Matrix<double, 3, 2> Prf = covariance_.block<3, 2>(0, o);
  const Eigen::Matrix2d Pff = covariance_.block<2, 2>(o, o);
  const Eigen::Matrix2d cross = Hp * Prf * Hf.transpose();
  Eigen::Matrix2d S = Hp * Prr * Hp.transpose() + cross + cross.transpose() +
                      Hf * Pff * Hf.transpose() + R;
  return 0.5 * (S + S.transpose());
}

Status Ekf::Predicted(LandmarkId id, EdgeKind kind, const Eigen::Matrix2d& R,
                      Eigen::Vector2d* z_hat, Eigen::Matrix2d* S) const {
  auto it = index_.find(id);
  if (it == index_.end()) {
    return Status::Error("unknown feature id " + std::to_string(id));
  }
  if (!IsFeatureKind(kind) || KindOf(kind) != features_[it->second].kind) {
    return Status::Error("feature " + std::to_string(id) +
                         " cannot be observed as " + EdgeKindName(kind));
  }
  Eigen::Matrix<double, 2, 3> Hp;
  Eigen::Matrix2d Hf;
  Linearise(it->second, kind, z_hat, &Hp, &Hf);
  *S = InnovationCovariance(it->second, Hp, Hf, R);
  return Status::Ok();
}

std::vector<LandmarkId> Ekf::FeatureIds() const {
  std::vector<LandmarkId> ids;
  ids.reserve(features_.size());
  for (const FeatureSlot& f : features_) ids.push_back(f.id);
  return ids;
}

Eigen::Vector2d Ekf::Feature(LandmarkId id) const {
  auto it = index_.find(id);
  CHECK(it != index_.end()) << "unknown feature " << id;
  return mean_.segment<2>(Offset(it->second));
}

Eigen::Matrix2d Ekf::FeatureCovariance(LandmarkId id) const {
  auto it = index_.find(id);
  CHECK(it != index_.end()) << "unknown feature " << id;
  const int o = Offset(it->second);
  return covariance_.block<2, 2>(o, o);
}

LandmarkKind Ekf::FeatureKind(LandmarkId id) const {
  auto it = index_.find(id);
  CHECK(it != index_.end()) << "unknown feature " << id;
  return features_[it->second].kind;
}

void Ekf::AddFeature(LandmarkId id, const EkfObservation& obs) {
  Eigen::Matrix<double, 2, 3> Gx;
  Eigen::Matrix2d Gz;
  const Eigen::Vector2d f = Differentiate(
      [kind = obs.kind](const Vector3<Jet5>& p, const Vector2<Jet5>& z) {
        return InverseObserve(kind, p, z);
      },
      mean_.head<3>(), obs.z, &Gx, &Gz);
  const int N = StateDim();
  // Eq. 5.33 with the pose part of the Jacobian (the new feature depends on
  // the pose estimate, so it is correlated with everything the pose is).
  const Eigen::MatrixXd P_f_all = Gx * covariance_.topRows(3);  // 2 x N
  const Eigen::Matrix2d Pff =
      Gx * covariance_.topLeftCorner<3, 3>() * Gx.transpose() +
      Gz * obs.covariance * Gz.transpose();
  mean_.conservativeResize(N + 2);
  mean_.tail<2>() = f;
  covariance_.conservativeResize(N + 2, N + 2);
  covariance_.block(N, 0, 2, N) = P_f_all;
  covariance_.block(0, N, N, 2) = P_f_all.transpose();
  covariance_.block<2, 2>(N, N) = 0.5 * (Pff + Pff.transpose());
  index_[id] = static_cast<int>(features_.size());
  features_.push_back({id, KindOf(obs.kind)});
}

void Ekf::Normalise() {
  mean_(2) = WrapAngle(mean_(2));
  for (size_t j = 0; j < features_.size(); ++j) {
    if (features_[j].kind != LandmarkKind::kLine) continue;
    const int o = Offset(static_cast<int>(j));
    // A line's d < 0 is the same line as (alpha + pi, -d): flip, and flip
    // the covariance rows/columns of d with it (Jacobian diag(1, -1)).
    if (mean_(o + 1) < 0.0) {
      mean_(o) += kPi;
      mean_(o + 1) = -mean_(o + 1);
      covariance_.row(o + 1) *= -1.0;
      covariance_.col(o + 1) *= -1.0;
    }
    mean_(o) = WrapAngle(mean_(o));
  }
}

Status Ekf::Update(const std::vector<EkfObservation>& observations,
                   EkfUpdateSummary* summary) {
  EkfUpdateSummary out;
  out.observations = static_cast<int>(observations.size());
  out.landmark_of_observation.assign(observations.size(), -1);
  // Validate everything first: an error must leave the state untouched.
  for (size_t i = 0; i < observations.size(); ++i) {
    const EkfObservation& o = observations[i];
    const std::string where = "observation " + std::to_string(i) + ": ";
    if (!IsFeatureKind(o.kind)) {
      return Status::Error(where + "kind must be point, range-bearing or line");
    }
    if (!o.z.allFinite()) return Status::Error(where + "z is not finite");
    Status s = ValidCovariance(o.covariance);
    if (!s.ok()) return Status::Error(where + s.message());
    if (options_.known_association && o.landmark < 0) {
      return Status::Error(where + "known association needs a landmark id");
    }
    if (options_.known_association) {
      auto it = index_.find(o.landmark);
      if (it != index_.end() && features_[it->second].kind != KindOf(o.kind)) {
        return Status::Error(where + "landmark " + std::to_string(o.landmark) +
                             " is not a " + EdgeKindName(o.kind) + " feature");
      }
    }
  }

  // Association: feature index per observation, -1 = new, -2 = dropped.
  std::vector<int> feature_of(observations.size(), -1);
  if (options_.known_association) {
    for (size_t i = 0; i < observations.size(); ++i) {
      auto it = index_.find(observations[i].landmark);
      feature_of[i] = it == index_.end() ? -1 : it->second;
    }
    // Two observations of one new landmark in one scan: the second one is
    // an update after the first initialises it; keep it simple and drop it.
    for (size_t i = 0; i < observations.size(); ++i) {
      for (size_t k = 0; k < i; ++k) {
        if (observations[k].landmark == observations[i].landmark &&
            feature_of[k] == -1 && feature_of[i] == -1) {
          feature_of[i] = -2;
        }
      }
    }
  } else {
    std::vector<std::vector<AssociationCandidate>> candidates(
        observations.size());
    for (size_t i = 0; i < observations.size(); ++i) {
      const EkfObservation& o = observations[i];
      for (size_t j = 0; j < features_.size(); ++j) {
        if (features_[j].kind != KindOf(o.kind)) continue;
        Eigen::Vector2d z_hat;
        Eigen::Matrix<double, 2, 3> Hp;
        Eigen::Matrix2d Hf;
        Linearise(static_cast<int>(j), o.kind, &z_hat, &Hp, &Hf);
        AssociationCandidate c;
        c.feature_id = static_cast<int>(j);
        c.innovation = MeasurementInnovation(o.kind, o.z, z_hat);
        c.innovation_covariance =
            InnovationCovariance(static_cast<int>(j), Hp, Hf, o.covariance);
        candidates[i].push_back(std::move(c));
      }
    }
    std::vector<Association> assoc;
    Status s = AssociateNearestNeighbourExclusive(candidates,
                                                  options_.association, &assoc);
    if (!s.ok()) return s;
    for (size_t i = 0; i < observations.size(); ++i) {
      if (assoc[i].ambiguous) {
        feature_of[i] = -2;
      } else if (!assoc[i].is_new) {
        feature_of[i] = assoc[i].feature_id;
      }
    }
  }

  // Batch update (eq. 5.34-5.37) of the associated observations.
  std::vector<int> rows;  // observation indices in the batch
  for (size_t i = 0; i < observations.size(); ++i) {
    if (feature_of[i] >= 0) rows.push_back(static_cast<int>(i));
  }
  const int m = 2 * static_cast<int>(rows.size());
  const int N = StateDim();
  if (m > 0) {
    std::vector<Eigen::Matrix<double, 2, 3>> Hp(rows.size());
    std::vector<Eigen::Matrix2d> Hf(rows.size());
    Eigen::VectorXd mu(m);
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(m, m);
    Eigen::MatrixXd PHt(N, m);  // P H^T, using the sparsity of H
    for (size_t r = 0; r < rows.size(); ++r) {
      const EkfObservation& o = observations[rows[r]];
      const int j = feature_of[rows[r]];
      Eigen::Vector2d z_hat;
      Linearise(j, o.kind, &z_hat, &Hp[r], &Hf[r]);
      mu.segment<2>(2 * r) = MeasurementInnovation(o.kind, o.z, z_hat);
      R.block<2, 2>(2 * r, 2 * r) = o.covariance;
      PHt.middleCols<2>(2 * r) =
          covariance_.leftCols<3>() * Hp[r].transpose() +
          covariance_.middleCols<2>(Offset(j)) * Hf[r].transpose();
    }
    // H P H^T: rows of PHt at the pose and at each feature.
    Eigen::MatrixXd HPHt(m, m);
    for (size_t r = 0; r < rows.size(); ++r) {
      const int j = feature_of[rows[r]];
      HPHt.middleRows<2>(2 * r) =
          Hp[r] * PHt.topRows<3>() + Hf[r] * PHt.middleRows<2>(Offset(j));
    }
    Eigen::MatrixXd S = HPHt + R;
    S = 0.5 * (S + S.transpose());
    Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success || !llt.matrixLLT().allFinite()) {
      return Status::Error(
          "innovation covariance of the batch update is not positive "
          "definite");
    }
    // K = P H^T S^-1.
    const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();
    out.nis = mu.dot(llt.solve(mu));
    out.nis_dof = m;
    // Joseph form (I - K H) P (I - K H)^T + K R K^T, evaluated as
    //   A = (I - K H) P = P - K (P H^T)^T              (N^2 m)
    //   B = A H^T = P H^T - K (H P H^T)                (N m^2)
    //   P' = A - B K^T + K R K^T                        (N^2 m)
    // as three rank-m updates of P in place (no N x N temporaries: on a
    // 1000-feature map those allocations cost more than the arithmetic).
    Eigen::MatrixXd B = PHt;
    B.noalias() -= K * HPHt;
    const Eigen::MatrixXd RKt = R * K.transpose();
    const Eigen::VectorXd delta = K * mu;
    if (!K.allFinite() || !B.allFinite() || !delta.allFinite()) {
      return Status::Error("EKF update produced a non-finite gain");
    }
    covariance_.noalias() -= K * PHt.transpose();
    covariance_.noalias() -= B * K.transpose();
    covariance_.noalias() += K * RKt;
    mean_ += delta;
    // Symmetrise: (P + P^T) / 2, in place.
    for (int c = 0; c < N; ++c) {
      for (int r = c + 1; r < N; ++r) {
        const double v = 0.5 * (covariance_(r, c) + covariance_(c, r));
        covariance_(r, c) = v;
        covariance_(c, r) = v;
      }
    }
    Normalise();
    for (int r : rows) {
      out.landmark_of_observation[r] = features_[feature_of[r]].id;
    }
    out.associated = static_cast<int>(rows.size());
  }

  // New features (eq. 5.31-5.33), from the updated pose.
  for (size_t i = 0; i < observations.size(); ++i) {
    if (feature_of[i] == -2) {
      ++out.dropped;
      continue;
    }
    if (feature_of[i] != -1) continue;
    LandmarkId id = observations[i].landmark;
    if (!options_.known_association) {
      while (index_.count(next_new_id_) > 0) ++next_new_id_;
      id = next_new_id_++;
    }
    AddFeature(id, observations[i]);
    out.landmark_of_observation[i] = id;
    ++out.new_features;
  }
  Normalise();
  if (summary != nullptr) *summary = std::move(out);
  return Status::Ok();
}

}  // namespace splam
