#include "planning/point_active_slam.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "factors/angle.h"
#include "factors/range_bearing_factor.h"

namespace splam {
namespace {

using Jet5 = ceres::Jet<double, 5>;

// h(x, f) and its Jacobians from the one definition in factors/.
void LineariseRangeBearing(const Eigen::Vector3d& pose,
                           const Eigen::Vector2d& feature,
                           Eigen::Matrix<double, 2, 3>* H_pose,
                           Eigen::Matrix2d* H_feature) {
  Vector3<Jet5> p;
  Vector2<Jet5> f;
  for (int i = 0; i < 3; ++i) p(i) = Jet5(pose(i), i);
  for (int i = 0; i < 2; ++i) f(i) = Jet5(feature(i), 3 + i);
  const Vector2<Jet5> z = ObserveRangeBearing<Jet5>(p, f);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) (*H_pose)(r, c) = z(r).v(c);
    for (int c = 0; c < 2; ++c) (*H_feature)(r, c) = z(r).v(3 + c);
  }
}

// The single-agent EETS model (see eets.h for the concept).
class PointSlamModel {
 public:
  struct AgentNode {
    Eigen::Vector3d pose = Eigen::Vector3d::Zero();
    int option = -1;
    int hold = 1;
  };
  using JointNode = SlamPrediction;

  PointSlamModel(const ActiveSlamSetup& setup,
                 const PlanningConstraints& constraints, SlamPrediction root)
      : setup_(setup),
        constraints_(constraints),
        controls_(setup.Controls()),
        root_(std::move(root)) {
    root_.observations = 0;
  }

  int num_agents() const { return 1; }
  int num_options(int) const { return static_cast<int>(controls_.size()); }
  AgentNode RootAgent(int) const {
    AgentNode node;
    node.pose = root_.mean.head<3>();
    return node;
  }
  JointNode RootJoint() const { return root_; }

  bool PredictAgent(int, const AgentNode& parent, int option, int hold,
                    AgentNode* child) const {
    const UnicycleControl& u = controls_[option];
    Eigen::Vector3d pose = parent.pose;
    for (int h = 0; h < hold; ++h) {
      pose = UnicycleStep<double>(pose, u.v_mps, u.omega_radps, u.dt_s);
      pose(2) = WrapAngle(pose(2));
      if (!PositionFeasible(setup_, constraints_, pose.head<2>())) return false;
    }
    child->pose = pose;
    child->option = option;
    child->hold = hold;
    return true;
  }

  void Update(const JointNode& parent, const AgentNode* const* children,
              JointNode* child) const {
    *child = parent;
    const AgentNode& a = *children[0];
    for (int h = 0; h < a.hold; ++h) {
      PredictStepUnderAssumptions(setup_, controls_[a.option], child);
    }
  }

  double Value(const JointNode& node) const {
    return -TracePerRow(node.covariance);
  }
  double Gain(const JointNode& node) const { return node.observations; }

 private:
  const ActiveSlamSetup& setup_;
  const PlanningConstraints& constraints_;
  std::vector<UnicycleControl> controls_;
  SlamPrediction root_;
};

}  // namespace

Eigen::Matrix2d PointSensor::Covariance() const {
  return Eigen::Vector2d(sigma_range_m * sigma_range_m,
                         sigma_bearing_rad * sigma_bearing_rad)
      .asDiagonal();
}

bool PointSensor::Sees(const Eigen::Vector3d& pose,
                       const Eigen::Vector2d& p) const {
  const Eigen::Vector2d d = p - pose.head<2>();
  const double range = d.norm();
  if (!(range >= min_range_m) || range > max_range_m) return false;
  if (fov_half_angle_rad >= kPi) return true;
  const double bearing = WrapAngle(std::atan2(d(1), d(0)) - pose(2));
  return std::abs(bearing) <= fov_half_angle_rad;
}

bool PointSensor::IsValid(std::string* error) const {
  if (!(max_range_m > 0.0) || !(min_range_m >= 0.0) ||
      !(min_range_m < max_range_m)) {
    *error = "sensor: need 0 <= min_range < max_range";
    return false;
  }
  if (!(fov_half_angle_rad > 0.0)) {
    *error = "sensor: field of view must be > 0";
    return false;
  }
  if (!(sigma_range_m > 0.0) || !(sigma_bearing_rad > 0.0) ||
      !std::isfinite(sigma_range_m) || !std::isfinite(sigma_bearing_rad)) {
    *error = "sensor: noise sigmas must be finite and > 0";
    return false;
  }
  return true;
}

bool ActiveSlamSetup::IsValid(std::string* error) const {
  if (!sensor.IsValid(error)) return false;
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    *error = "dt must be finite and > 0";
    return false;
  }
  if (!(speed_mps >= 0.0) || !(max_omega_radps > 0.0) ||
      !std::isfinite(speed_mps) || !std::isfinite(max_omega_radps)) {
    *error = "speed must be >= 0 and max turn rate > 0 (finite)";
    return false;
  }
  if (num_options < 1 || num_options > 64) {
    *error = "options (N_omega) must be in [1, 64]";
    return false;
  }
  if (fixed_option >= num_options) {
    *error = "fixed_option must be < options";
    return false;
  }
  if (!(world_half_size_m > boundary_margin_m) || !(boundary_margin_m >= 0)) {
    *error = "world half size must exceed the boundary margin";
    return false;
  }
  if (!(motion_noise.sigma_v_mps >= 0.0) ||
      !(motion_noise.sigma_omega_radps >= 0.0) ||
      !(motion_noise.stabilising_noise_per_s >= 0.0)) {
    *error = "motion noise must be >= 0";
    return false;
  }
  if (!eets.IsValid(error)) return false;
  return EetsSizeFits(eets.horizon, {num_options},
                      sizeof(PointSlamModel::AgentNode) + 1.0, error);
}

std::vector<UnicycleControl> ActiveSlamSetup::Controls() const {
  std::vector<UnicycleControl> controls(num_options);
  for (int k = 0; k < num_options; ++k) {
    controls[k].v_mps = speed_mps;
    controls[k].omega_radps =
        num_options == 1
            ? 0.0
            : -max_omega_radps + 2.0 * max_omega_radps * k / (num_options - 1);
    controls[k].dt_s = dt_s;
  }
  return controls;
}

UnicycleControl ActiveSlamSetup::StopAndTurn() const {
  UnicycleControl u;
  u.v_mps = 0.0;
  u.omega_radps = max_omega_radps;
  u.dt_s = dt_s;
  return u;
}

int PredictStepUnderAssumptions(const ActiveSlamSetup& setup,
                                const UnicycleControl& u,
                                SlamPrediction* state) {
  Eigen::VectorXd& x = state->mean;
  Eigen::MatrixXd& P = state->covariance;
  const int n = static_cast<int>(x.size());
  // Prediction (eq. 4.8): the same algebra as Ekf::Predict.
  Eigen::Matrix3d F;
  Eigen::Matrix<double, 3, 2> G;
  Eigen::Vector3d next =
      UnicycleStep<double>(x.head<3>(), u.v_mps, u.omega_radps, u.dt_s, &F, &G);
  next(2) = WrapAngle(next(2));
  const UnicycleNoise& noise = setup.motion_noise;
  const Eigen::Matrix2d Pw =
      Eigen::Vector2d(noise.sigma_v_mps * noise.sigma_v_mps,
                      noise.sigma_omega_radps * noise.sigma_omega_radps)
          .asDiagonal();
  const Eigen::Matrix3d Prr = P.topLeftCorner<3, 3>();
  Eigen::Matrix3d Prr_new = F * Prr * F.transpose() + G * Pw * G.transpose();
  if (u.IsMoving()) {
    Prr_new +=
        noise.stabilising_noise_per_s * u.dt_s * Eigen::Matrix3d::Identity();
  }
  if (n > 3) {
    const Eigen::MatrixXd Prf = F * P.topRightCorner(3, n - 3);
    P.topRightCorner(3, n - 3) = Prf;
    P.bottomLeftCorner(n - 3, 3) = Prf.transpose();
  }
  P.topLeftCorner<3, 3>() = 0.5 * (Prr_new + Prr_new.transpose());
  x.head<3>() = next;

  // Assumption I: the features seen from the predicted mean pose.
  const int J = (n - 3) / 2;
  std::vector<int> seen;
  for (int j = 0; j < J; ++j) {
    if (setup.sensor.Sees(next, x.segment<2>(3 + 2 * j))) seen.push_back(j);
  }
  const int m = static_cast<int>(seen.size());
  if (m == 0) return 0;
  // Assumption II: zero innovation, so only P changes (eq. 4.16).
  std::vector<Eigen::Matrix<double, 2, 3>> Hp(m);
  std::vector<Eigen::Matrix2d> Hf(m);
  Eigen::MatrixXd W(n, 2 * m);  // P^- H^T
  for (int k = 0; k < m; ++k) {
    const int o = 3 + 2 * seen[k];
    LineariseRangeBearing(next, x.segment<2>(o), &Hp[k], &Hf[k]);
    W.middleCols<2>(2 * k) = P.leftCols<3>() * Hp[k].transpose() +
                             P.middleCols<2>(o) * Hf[k].transpose();
  }
  Eigen::MatrixXd S(2 * m, 2 * m);  // H P^- H^T + Sigma
  const Eigen::Matrix2d R = setup.sensor.Covariance();
  for (int k = 0; k < m; ++k) {
    const int o = 3 + 2 * seen[k];
    S.middleRows<2>(2 * k) =
        Hp[k] * W.topRows<3>() + Hf[k] * W.middleRows<2>(o);
    S.block<2, 2>(2 * k, 2 * k) += R;
  }
  S = 0.5 * (S + S.transpose());
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  // P = P^- - K S K^T = P^- - W S^-1 W^T.
  const Eigen::MatrixXd V = llt.matrixL().solve(W.transpose());  // L^-1 W^T
  P.noalias() -= V.transpose() * V;
  P = 0.5 * (P + P.transpose()).eval();
  state->observations += m;
  return m;
}

double TracePerRow(const Eigen::MatrixXd& covariance) {
  if (covariance.rows() == 0) return 0.0;
  return covariance.trace() / static_cast<double>(covariance.rows());
}

namespace {

// A state (x, y, theta, f_0, f_1, ...) with at least `min_features`
// features, a covariance of its size, all finite; `what` names the caller.
Status CheckSlamState(const Eigen::VectorXd& mean,
                      const Eigen::MatrixXd& covariance,
                      const std::string& what, int min_features) {
  const Eigen::Index n = mean.size();
  if (n < 3 + 2 * min_features || (n - 3) % 2 != 0 || covariance.rows() != n ||
      covariance.cols() != n) {
    return Status::Error(
        what + ": need a state (x, y, theta, features)" +
        (min_features > 0
             ? " with at least " + std::to_string(min_features) + " features"
             : std::string()) +
        " and a matching covariance, got " + std::to_string(n) + " and " +
        std::to_string(covariance.rows()) + " x " +
        std::to_string(covariance.cols()));
  }
  if (!mean.allFinite() || !covariance.allFinite()) {
    return Status::Error(what + ": non-finite mean or covariance");
  }
  return Status::Ok();
}

}  // namespace

Status ComputeRigidMapUncertainty(const Eigen::VectorXd& mean,
                                  const Eigen::MatrixXd& covariance,
                                  RigidMapUncertainty* out) {
  const Eigen::Index n = mean.size();
  if (out == nullptr) return Status::Error("rigid map uncertainty: no output");
  const Status valid =
      CheckSlamState(mean, covariance, "rigid map uncertainty", 2);
  if (!valid.ok()) return valid;
  const Eigen::Index J = (n - 3) / 2;
  Eigen::MatrixXd G(2 * J, 3);
  for (Eigen::Index i = 0; i < J; ++i) {
    const double x = mean(3 + 2 * i), y = mean(4 + 2 * i);
    G.row(2 * i) << 1.0, 0.0, -y;
    G.row(2 * i + 1) << 0.0, 1.0, x;
  }
  const Eigen::Matrix3d GtG = G.transpose() * G;
  const Eigen::Vector3d eig =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(GtG).eigenvalues();
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(GtG);
  if (ldlt.info() != Eigen::Success || !(eig(0) > 1e-12 * eig(2))) {
    return Status::Error(
        "rigid map uncertainty: the features do not fix a rotation (all at "
        "one point)");
  }
  const Eigen::MatrixXd A = ldlt.solve(G.transpose());
  const Eigen::MatrixXd P = covariance.bottomRightCorner(2 * J, 2 * J);
  const Eigen::Matrix3d S = A * P * A.transpose();
  const double total = P.trace();
  RigidMapUncertainty r;
  r.fraction = total > 0.0 ? (G * S * G.transpose()).trace() / total : 0.0;
  r.sigma_x_m = std::sqrt(std::max(0.0, S(0, 0)));
  r.sigma_y_m = std::sqrt(std::max(0.0, S(1, 1)));
  r.sigma_theta_rad = std::sqrt(std::max(0.0, S(2, 2)));
  *out = r;
  return Status::Ok();
}

Status ComputeStartRotation(const Eigen::VectorXd& mean,
                            const Eigen::MatrixXd& covariance,
                            const Eigen::Vector2d& start,
                            const std::vector<int>& start_features,
                            StartRotation* out) {
  const Eigen::Index n = mean.size();
  if (out == nullptr) return Status::Error("start rotation: no output");
  const Status valid = CheckSlamState(mean, covariance, "start rotation", 0);
  if (!valid.ok()) return valid;
  if (!start.allFinite()) {
    return Status::Error("start rotation: non-finite start position");
  }
  if (start_features.empty()) {
    return Status::Error("start rotation: no features seen from the start");
  }
  const int J = static_cast<int>((n - 3) / 2);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(n);
  const double k = 1.0 / static_cast<double>(start_features.size());
  std::vector<bool> listed(J, false);
  for (int j : start_features) {
    if (j < 0 || j >= J) {
      return Status::Error("start rotation: feature index " +
                           std::to_string(j) + " is not in the state (" +
                           std::to_string(J) + " features)");
    }
    if (listed[j]) {
      return Status::Error("start rotation: feature index " +
                           std::to_string(j) + " is listed twice");
    }
    listed[j] = true;
    const Eigen::Vector2d d = mean.segment<2>(3 + 2 * j) - start;
    const double r2 = d.squaredNorm();
    if (!(r2 > 1e-12)) {
      return Status::Error("start rotation: feature index " +
                           std::to_string(j) + " sits at the start");
    }
    a.segment<2>(3 + 2 * j) += k * Eigen::Vector2d(-d.y(), d.x()) / r2;
  }
  const double var = std::max(0.0, a.dot(covariance * a));
  double sum_r2 = 0.0;
  for (int j = 0; j < J; ++j) {
    sum_r2 += (mean.segment<2>(3 + 2 * j) - start).squaredNorm();
  }
  out->sigma_theta_rad = std::sqrt(var);
  out->trace_per_row = var * sum_r2 / static_cast<double>(n);
  // P conditioned on the start features: Schur complement of P_ss.
  const int m = static_cast<int>(start_features.size());
  Eigen::MatrixXd S(n, 2 * m);  // the start features' columns of P
  for (int i = 0; i < m; ++i) {
    S.middleCols<2>(2 * i) =
        covariance.middleCols<2>(3 + 2 * start_features[i]);
  }
  Eigen::MatrixXd Pss(2 * m, 2 * m);
  for (int i = 0; i < m; ++i) {
    Pss.middleRows<2>(2 * i) = S.middleRows<2>(3 + 2 * start_features[i]);
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(Pss);
  out->conditional_trace_per_row = -1.0;
  if (llt.info() == Eigen::Success) {
    // trace(P - S P_ss^-1 S^T) over every row; the start rows come out 0.
    const Eigen::MatrixXd L_inv_St = llt.matrixL().solve(S.transpose());
    const double explained = L_inv_St.squaredNorm();
    out->conditional_trace_per_row =
        std::max(0.0, covariance.trace() - explained) / static_cast<double>(n);
  }
  return Status::Ok();
}

Status PredictionFromBelief(const Belief& belief, SlamPrediction* state) {
  if (belief.agent_states.size() != 1 || belief.agent_states[0].size() != 3) {
    return Status::Error("active SLAM belief: need one 3-DOF robot pose");
  }
  const int n = 3 + 2 * static_cast<int>(belief.feature_means.size());
  if (belief.joint_covariance.rows() != n ||
      belief.joint_covariance.cols() != n) {
    return Status::Error("active SLAM belief: joint covariance is " +
                         std::to_string(belief.joint_covariance.rows()) + "x" +
                         std::to_string(belief.joint_covariance.cols()) +
                         ", expected " + std::to_string(n) + " square");
  }
  if (!belief.joint_covariance.allFinite()) {
    return Status::Error("active SLAM belief: covariance is not finite");
  }
  if (!belief.agent_states[0].allFinite()) {
    return Status::Error("active SLAM belief: robot pose is not finite");
  }
  state->mean.resize(n);
  state->mean.head<3>() = belief.agent_states[0];
  for (size_t j = 0; j < belief.feature_means.size(); ++j) {
    if (belief.feature_means[j].size() != 2 ||
        !belief.feature_means[j].allFinite()) {
      return Status::Error("active SLAM belief: feature " + std::to_string(j) +
                           " is not a finite 2-D point");
    }
    state->mean.segment<2>(3 + 2 * j) = belief.feature_means[j];
  }
  state->covariance = belief.joint_covariance;
  state->observations = 0;
  return Status::Ok();
}

Belief BeliefFromSlamState(const Eigen::VectorXd& mean,
                           const Eigen::MatrixXd& covariance) {
  Belief belief;
  belief.agent_states.push_back(mean.head<3>());
  const int J = (static_cast<int>(mean.size()) - 3) / 2;
  for (int j = 0; j < J; ++j) {
    belief.feature_means.push_back(mean.segment<2>(3 + 2 * j));
    const Eigen::Matrix2d block = covariance.block<2, 2>(3 + 2 * j, 3 + 2 * j);
    belief.feature_information.push_back(block.inverse());
  }
  belief.joint_covariance = covariance;
  return belief;
}

bool PositionFeasible(const ActiveSlamSetup& setup,
                      const PlanningConstraints& constraints,
                      const Eigen::Vector2d& position) {
  const double limit = setup.BoxLimit();
  if (std::abs(position(0)) > limit || std::abs(position(1)) > limit) {
    return false;
  }
  for (const NoGoZone& zone : constraints.no_go) {
    if ((position - zone.center_m).squaredNorm() <
        zone.radius_m * zone.radius_m) {
      return false;
    }
  }
  return true;
}

double PositionViolation(const ActiveSlamSetup& setup,
                         const PlanningConstraints& constraints,
                         const Eigen::Vector2d& position) {
  const double limit = setup.BoxLimit();
  double violation = std::max(0.0, std::abs(position(0)) - limit) +
                     std::max(0.0, std::abs(position(1)) - limit);
  for (const NoGoZone& zone : constraints.no_go) {
    violation +=
        std::max(0.0, zone.radius_m - (position - zone.center_m).norm());
  }
  return violation;
}

UnicycleControl FallbackControl(const ActiveSlamSetup& setup,
                                const PlanningConstraints& constraints,
                                const Eigen::Vector3d& pose, bool* escape) {
  UnicycleControl stop = setup.StopAndTurn();
  const bool feasible = PositionFeasible(setup, constraints, pose.head<2>());
  if (escape != nullptr) *escape = !feasible;
  if (feasible) return stop;
  std::vector<UnicycleControl> candidates = setup.Controls();
  candidates.push_back(stop);
  stop.omega_radps = -stop.omega_radps;
  candidates.push_back(stop);
  // Lexicographic: the summed violation after the step, then after one more
  // straight step at speed (which of the turns on the spot faces the nearer
  // way out). The sum, not the worst constraint: inside overlapping discs
  // every step may deepen one of them, and a worst-first rule would then
  // turn on the spot for ever.
  UnicycleControl best = candidates.front();
  double best_violation = std::numeric_limits<double>::infinity();
  double best_ahead = best_violation;
  for (const UnicycleControl& u : candidates) {
    const Eigen::Vector3d next =
        UnicycleStep<double>(pose, u.v_mps, u.omega_radps, u.dt_s);
    const double violation =
        PositionViolation(setup, constraints, next.head<2>());
    const Eigen::Vector3d ahead =
        UnicycleStep<double>(next, setup.speed_mps, 0.0, setup.dt_s);
    const double violation_ahead =
        PositionViolation(setup, constraints, ahead.head<2>());
    if (violation < best_violation ||
        (violation == best_violation && violation_ahead < best_ahead)) {
      best_violation = violation;
      best_ahead = violation_ahead;
      best = u;
    }
  }
  return best;
}

Status PointMpcPlanner::Plan(const Belief& belief,
                             const PlanningConstraints& constraints,
                             PlanResult* result) {
  std::string error;
  if (!setup_.IsValid(&error)) return Status::Error("mpc: " + error);
  SlamPrediction root;
  Status s = PredictionFromBelief(belief, &root);
  if (!s.ok()) return s;
  const Eigen::Vector3d pose = root.mean.head<3>();
  const PointSlamModel model(setup_, constraints, std::move(root));
  const EetsResult eets = RunEets(model, setup_.eets);
  const std::vector<UnicycleControl> controls = setup_.Controls();
  auto as_vector = [](const UnicycleControl& u) {
    return Eigen::Vector2d(u.v_mps, u.omega_radps);
  };
  PlanResult out;
  out.summary = eets.summary;
  if (eets.summary.stop_reason == StopReason::kNoFeasibleControl) {
    out.controls = {as_vector(
        FallbackControl(setup_, constraints, pose, &out.summary.escape))};
    out.sequence = {out.controls};
  } else {
    for (const std::vector<int>& step : eets.options) {
      for (int h = 0; h < eets.summary.hold_steps; ++h) {
        out.sequence.push_back({as_vector(controls[step[0]])});
      }
    }
    out.controls = out.sequence.front();
  }
  *result = std::move(out);
  return Status::Ok();
}

RandomControlPlanner::RandomControlPlanner(ActiveSlamSetup setup)
    : setup_(setup), state_(setup_.seed * 0x9E3779B97F4A7C15ULL) {}

Status RandomControlPlanner::Plan(const Belief& belief,
                                  const PlanningConstraints& constraints,
                                  PlanResult* result) {
  SlamPrediction root;
  Status s = PredictionFromBelief(belief, &root);
  if (!s.ok()) return s;
  const std::vector<UnicycleControl> controls = setup_.Controls();
  std::vector<int> feasible;
  for (int k = 0; k < static_cast<int>(controls.size()); ++k) {
    const Eigen::Vector3d next =
        UnicycleStep<double>(root.mean.head<3>(), controls[k].v_mps,
                             controls[k].omega_radps, controls[k].dt_s);
    if (PositionFeasible(setup_, constraints, next.head<2>())) {
      feasible.push_back(k);
    }
  }
  PlanResult out;
  UnicycleControl u;
  if (feasible.empty()) {
    u = FallbackControl(setup_, constraints, root.mean.head<3>(),
                        &out.summary.escape);
    out.summary.stop_reason = StopReason::kNoFeasibleControl;
  } else {
    // splitmix64: a fixed, platform-independent sequence.
    state_ += 0x9E3779B97F4A7C15ULL;
    uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    u = controls[feasible[z % feasible.size()]];
    out.summary.stop_reason = StopReason::kRandomFeasible;
  }
  out.controls = {Eigen::Vector2d(u.v_mps, u.omega_radps)};
  out.sequence = {out.controls};
  out.summary.root_value = -TracePerRow(root.covariance);
  *result = std::move(out);
  return Status::Ok();
}

Status FixedControlPlanner::Plan(const Belief& belief,
                                 const PlanningConstraints&,
                                 PlanResult* result) {
  SlamPrediction root;
  Status s = PredictionFromBelief(belief, &root);
  if (!s.ok()) return s;
  const std::vector<UnicycleControl> controls = setup_.Controls();
  int k = setup_.fixed_option;
  if (k < 0) k = std::min(setup_.num_options - 1, setup_.num_options / 2 + 1);
  PlanResult out;
  out.controls = {Eigen::Vector2d(controls[k].v_mps, controls[k].omega_radps)};
  out.sequence = {out.controls};
  out.summary.root_value = -TracePerRow(root.covariance);
  *result = std::move(out);
  return Status::Ok();
}

}  // namespace splam
