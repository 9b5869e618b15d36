#include "planning/active_slam_loop.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>

#include "datasets/point_world_simulator.h"
#include "factors/angle.h"
#include "factors/range_bearing_factor.h"
#include "solvers/ekf.h"

namespace splam {
namespace {

ActivePreset BaseChapter4Preset() {
  ActivePreset p;
  ActiveSlamSetup& s = p.planner_setup.slam;
  s.dt_s = 0.4;  // 4.4.3
  s.speed_mps = 0.2;
  // The text's maximum turn rate (pi/180 rad/s, with sigma pi/60) is garbled
  // in the source: a robot turning 1 deg/s cannot stay inside 20 m x 20 m at
  // 0.2 m/s. We use pi/12 rad/s (turning radius 0.76 m).
  s.max_omega_radps = kPi / 12.0;
  s.sensor.sigma_range_m = 0.2;
  s.sensor.sigma_bearing_rad = kPi / 180.0;
  s.world_half_size_m = 10.0;  // 400 m^2
  s.boundary_margin_m = 0.3;
  s.motion_noise.stabilising_noise_per_s = 1e-6;
  s.eets.horizon = 3;
  s.eets.num_threads = 1;
  return p;
}

// (x, y, theta) NEES of `estimate` against `truth`, the heading error
// wrapped; -1 when the covariance has no Cholesky factor.
double PoseNees(const Eigen::Vector3d& truth, const Eigen::Vector3d& estimate,
                const Eigen::Matrix3d& covariance) {
  Eigen::Vector3d error = estimate - truth;
  error(2) = WrapAngle(error(2));
  const Eigen::LLT<Eigen::Matrix3d> llt(covariance);
  if (llt.info() != Eigen::Success) return -1.0;
  return error.dot(llt.solve(error));
}

}  // namespace

Status StateError(const Eigen::VectorXd& mean,
                  const std::vector<LandmarkId>& ids,
                  const Eigen::Vector3d& true_pose,
                  const std::map<LandmarkId, Eigen::Vector2d>& landmarks,
                  Eigen::VectorXd* error) {
  if (error == nullptr) return Status::Error("state error: no output");
  const int n = static_cast<int>(mean.size());
  if (n != 3 + 2 * static_cast<int>(ids.size())) {
    return Status::Error("state error: mean of size " + std::to_string(n) +
                         ", " + std::to_string(ids.size()) +
                         " feature ids (need 3 + 2 per feature)");
  }
  if (!mean.allFinite()) return Status::Error("state error: non-finite mean");
  if (!true_pose.allFinite()) {
    return Status::Error("state error: non-finite true pose");
  }
  Eigen::VectorXd e(n);
  e.head<3>() = mean.head<3>() - true_pose;
  e(2) = WrapAngle(e(2));
  for (size_t j = 0; j < ids.size(); ++j) {
    const auto it = landmarks.find(ids[j]);
    if (it == landmarks.end()) {
      return Status::Error("state error: feature id " + std::to_string(ids[j]) +
                           " is not in the world");
    }
    if (!it->second.allFinite()) {
      return Status::Error("state error: non-finite true position of feature " +
                           std::to_string(ids[j]));
    }
    e.segment<2>(3 + 2 * j) = mean.segment<2>(3 + 2 * j) - it->second;
  }
  *error = std::move(e);
  return Status::Ok();
}

Status StateNees(const Eigen::VectorXd& mean, const Eigen::MatrixXd& covariance,
                 const std::vector<LandmarkId>& ids,
                 const Eigen::Vector3d& true_pose,
                 const std::map<LandmarkId, Eigen::Vector2d>& landmarks,
                 double* nees) {
  if (nees == nullptr) return Status::Error("state NEES: no output");
  const int n = static_cast<int>(mean.size());
  if (covariance.rows() != n || covariance.cols() != n) {
    return Status::Error("state NEES: mean of size " + std::to_string(n) +
                         ", covariance " + std::to_string(covariance.rows()) +
                         "x" + std::to_string(covariance.cols()));
  }
  if (!covariance.allFinite()) {
    return Status::Error("state NEES: non-finite covariance");
  }
  Eigen::VectorXd error;
  const Status s = StateError(mean, ids, true_pose, landmarks, &error);
  if (!s.ok()) return s;
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance);
  *nees = llt.info() == Eigen::Success ? error.dot(llt.solve(error)) : -1.0;
  return Status::Ok();
}

namespace {

void SetNoise(const Eigen::Vector2d& level, ActiveSlamSetup* s) {
  s->motion_noise.sigma_v_mps = level(0);
  s->motion_noise.sigma_omega_radps = level(1);
}

}  // namespace

Status GetActivePreset(const std::string& name, ActivePreset* preset) {
  ActivePreset p = BaseChapter4Preset();
  const double deg = kPi / 180.0;
  p.name = name;
  if (name == "ch4-noise") {
    // 4.4.3.2 / Table 4-1: 20 features, N_omega = 3, T = 1000, sensor limits
    // removed, process noise (0.03 m/s, 3 deg/s) ... (0.06 m/s, 6 deg/s).
    p.num_landmarks = 20;
    p.steps = 1000;
    p.visible_at_start = -1;
    p.planner_setup.slam.num_options = 3;
    p.planner_setup.slam.sensor.max_range_m =
        std::numeric_limits<double>::infinity();
    p.planner_setup.slam.sensor.fov_half_angle_rad = kPi;
    const double sigma_v[] = {0.03, 0.04, 0.05, 0.06};
    for (int k = 0; k < 4; ++k) {
      p.noise_levels.emplace_back(sigma_v[k], (3 + k) * deg);
    }
  } else if (name == "ch4-attractor") {
    // 4.5.4 / Table 4-2: 22 features (3 visible at the start), range 5 m,
    // FOV +-pi/4, T = 3000. Noise: the first level of Table 4-1.
    p.num_landmarks = 22;
    p.steps = 3000;
    p.visible_at_start = 3;
    p.planner_setup.slam.num_options = 5;
    p.planner_setup.slam.sensor.max_range_m = 5.0;
    p.planner_setup.slam.sensor.fov_half_angle_rad = kPi / 4.0;
    p.noise_levels.emplace_back(0.03, 3.0 * deg);
  } else {
    return Status::Error("unknown preset '" + name +
                         "' (known: ch4-noise, ch4-attractor)");
  }
  SetNoise(p.noise_levels[0], &p.planner_setup.slam);
  *preset = std::move(p);
  return Status::Ok();
}

Status MakeActiveWorld(const ActivePreset& preset, uint32_t seed,
                       ActiveWorld* world) {
  const ActiveSlamSetup& s = preset.planner_setup.slam;
  PointWorldOptions o;
  o.world_size_m = 2.0 * s.world_half_size_m;
  o.num_landmarks = preset.num_landmarks;
  o.steps = 1;
  o.start_pose = Eigen::Vector3d::Zero();
  for (uint32_t attempt = 0; attempt < 10000; ++attempt) {
    PointWorldRun run;
    Status st = SimulatePointWorld(o, seed + 1000003u * attempt, &run);
    if (!st.ok()) return st;
    int visible = 0;
    bool too_close = false;
    for (const auto& [id, p] : run.true_landmarks) {
      if (s.sensor.Sees(o.start_pose, p)) ++visible;
      if (p.norm() < 1.0) too_close = true;
    }
    if (too_close) continue;
    if (preset.visible_at_start >= 0 && visible != preset.visible_at_start) {
      continue;
    }
    world->landmarks = run.true_landmarks;
    world->start = o.start_pose;
    return Status::Ok();
  }
  return Status::Error("preset " + preset.name +
                       ": no landmark layout with the requested start "
                       "visibility in 10000 draws");
}

Status RunActiveSlam(
    const ActiveWorld& world, const ActiveRunOptions& options,
    ActiveRunResult* result,
    const std::function<void(int, const ActiveStepRecord&)>& after_step) {
  const ActiveSlamSetup& setup = options.setup.slam;
  std::string error;
  if (!setup.IsValid(&error)) return Status::Error("active setup: " + error);
  if (!options.setup.attractor.IsValid(&error)) {
    return Status::Error("attractor: " + error);
  }
  if (options.steps < 1) return Status::Error("steps must be >= 1");
  std::unique_ptr<Planner> planner;
  Status s =
      ActiveSlamPlanners().Create(options.planner, options.setup, &planner);
  if (!s.ok()) return s;
  const auto* attractor_planner =
      dynamic_cast<const AttractorMpcPlanner*>(planner.get());

  ActiveEstimatorOptions estimator_options = options.estimator;
  estimator_options.motion_noise = setup.motion_noise;
  std::unique_ptr<ActiveEstimator> estimator;
  s = CreateActiveEstimator(estimator_options, &estimator);
  if (!s.ok()) return s;
  s = estimator->Initialize(world.start);
  if (!s.ok()) return s;

  std::seed_seq control_seq{options.seed, 1u}, sensor_seq{options.seed, 2u},
      truth_seq{options.seed, 3u};
  std::mt19937_64 control_rng(control_seq);
  std::mt19937_64 sensor_rng(sensor_seq);
  std::mt19937_64 truth_rng(truth_seq);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Matrix2d R = setup.sensor.Covariance();

  auto observe = [&](const Eigen::Vector3d& pose) {
    std::vector<EkfObservation> obs;
    for (const auto& [id, p] : world.landmarks) {
      if (!setup.sensor.Sees(pose, p)) continue;
      EkfObservation o;
      o.kind = EdgeKind::kRangeBearing;
      o.z = ObserveRangeBearing<double>(pose, p);
      o.z(0) += setup.sensor.sigma_range_m * normal(sensor_rng);
      o.z(1) = WrapAngle(o.z(1) +
                         setup.sensor.sigma_bearing_rad * normal(sensor_rng));
      o.covariance = R;
      o.landmark = id;
      obs.push_back(o);
    }
    return obs;
  };

  const double range = std::isfinite(setup.sensor.max_range_m)
                           ? setup.sensor.max_range_m
                           : setup.world_half_size_m;
  ExplorationGrid metric(setup.world_half_size_m,
                         options.setup.attractor.grid_spacing_factor * range);
  ActiveRunResult out;
  out.exploration_points = metric.remaining();
  Eigen::Vector3d truth = world.start;
  RemoveExplored(options.setup.attractor, setup.sensor, truth, &metric);
  s = estimator->Observe(observe(truth));
  if (!s.ok()) return Status::Error("step 0: " + s.message());
  // What the start fixes: the features seen from it (by id, so the
  // estimator's order does not matter) and their rotation about it.
  const std::vector<LandmarkId> start_ids = estimator->feature_ids();
  auto start_rotation = [&](StartRotation* r) {
    std::vector<int> index;
    const std::vector<LandmarkId>& ids = estimator->feature_ids();
    for (LandmarkId id : start_ids) {
      const auto it = std::find(ids.begin(), ids.end(), id);
      if (it != ids.end()) index.push_back(static_cast<int>(it - ids.begin()));
    }
    return ComputeStartRotation(estimator->mean(), estimator->covariance(),
                                world.start.head<2>(), index, r)
        .ok();
  };
  out.start_features = static_cast<int>(start_ids.size());
  StartRotation rotation0;
  if (start_rotation(&rotation0)) {
    out.start_rotation_sigma0_rad = rotation0.sigma_theta_rad;
  }

  double total_ms = 0.0, nees_sum = 0.0;
  for (int t = 0; t < options.steps; ++t) {
    const Belief belief =
        BeliefFromSlamState(estimator->mean(), estimator->covariance());
    PlanningConstraints constraints;
    for (const Eigen::VectorXd& f : belief.feature_means) {
      constraints.no_go.push_back({f, 0.3});
    }
    PlanResult plan;
    const auto start = std::chrono::steady_clock::now();
    s = planner->Plan(belief, constraints, &plan);
    const double ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start)
                          .count();
    if (!s.ok())
      return Status::Error("step " + std::to_string(t) + ": " + s.message());
    total_ms += ms;
    // No branch feasible: a stop-and-turn, or (FallbackControl) a way out of
    // a constraint the estimate already violates.
    const bool infeasible =
        plan.summary.stop_reason == StopReason::kNoFeasibleControl;
    const bool escape = infeasible && plan.summary.escape;
    if (infeasible) ++out.infeasible_stops;
    if (escape) ++out.escape_moves;
    UnicycleControl u;
    u.v_mps = plan.controls[0](0);
    u.omega_radps = plan.controls[0](1);
    u.dt_s = setup.dt_s;
    // Truth follows the command (+ Q while moving); odometry is noisy.
    truth = UnicycleStep<double>(truth, u.v_mps, u.omega_radps, u.dt_s);
    if (u.IsMoving()) {
      const double q =
          std::sqrt(setup.motion_noise.stabilising_noise_per_s * u.dt_s);
      for (int i = 0; i < 3; ++i) truth(i) += q * normal(truth_rng);
    }
    truth(2) = WrapAngle(truth(2));
    UnicycleControl measured = u;
    measured.v_mps += setup.motion_noise.sigma_v_mps * normal(control_rng);
    measured.omega_radps +=
        setup.motion_noise.sigma_omega_radps * normal(control_rng);
    s = estimator->Step(measured, observe(truth));
    if (!s.ok())
      return Status::Error("step " + std::to_string(t + 1) + ": " +
                           s.message());
    RemoveExplored(options.setup.attractor, setup.sensor, truth, &metric);

    ActiveStepRecord rec;
    rec.step = t + 1;
    rec.true_pose = truth;
    rec.estimated_pose = estimator->Pose();
    rec.trace_per_row = TracePerRow(estimator->covariance());
    rec.pose_covariance = estimator->covariance().topLeftCorner<3, 3>();
    rec.pose_nees = PoseNees(truth, rec.estimated_pose, rec.pose_covariance);
    if (rec.pose_nees >= 0.0) {
      nees_sum += rec.pose_nees;
      ++out.nees_steps;
    }
    rec.coverage_pct = metric.CoveragePct();
    rec.features = estimator->NumFeatures();
    rec.plan_ms = ms;
    rec.stop_reason =
        escape ? "escape" : StopReasonName(plan.summary.stop_reason);
    if (attractor_planner != nullptr) {
      rec.mode = ActiveModeName(attractor_planner->machine().current().mode);
      rec.has_attractor = attractor_planner->has_attractor();
      rec.attractor = attractor_planner->attractor();
      rec.reference = attractor_planner->machine().current().reference;
    }
    if (out.steps_to_full_coverage < 0 && metric.remaining().empty()) {
      out.steps_to_full_coverage = t + 1;
    }
    if (after_step) after_step(estimator->StateDim(), rec);
    out.records.push_back(rec);
  }
  out.coverage_pct = metric.CoveragePct();
  out.final_trace_per_row = TracePerRow(estimator->covariance());
  out.ms_per_plan = total_ms / options.steps;
  out.features_found = estimator->NumFeatures();
  if (out.nees_steps > 0) out.mean_pose_nees = nees_sum / out.nees_steps;
  if (attractor_planner != nullptr) {
    out.transitions = attractor_planner->machine().transitions();
  }
  StartRotation rotation;
  if (start_rotation(&rotation)) {
    out.start_rotation_sigma_rad = rotation.sigma_theta_rad;
    out.start_rotation_trace_per_row = rotation.trace_per_row;
    out.start_conditional_trace_per_row = rotation.conditional_trace_per_row;
  }
  out.mean = estimator->mean();
  out.covariance = estimator->covariance();
  out.feature_ids = estimator->feature_ids();
  double nees = -1.0;
  s = StateNees(out.mean, out.covariance, out.feature_ids, truth,
                world.landmarks, &nees);
  if (!s.ok()) return Status::Error("final belief: " + s.message());
  if (nees >= 0.0) {
    out.final_nees = nees;
    out.final_nees_dof = static_cast<int>(out.mean.size());
  }
  Eigen::VectorXd final_error;
  s = StateError(out.mean, out.feature_ids, truth, world.landmarks,
                 &final_error);
  if (!s.ok()) return Status::Error("final belief: " + s.message());
  out.final_sq_error_per_row = final_error.squaredNorm() / final_error.size();
  *result = std::move(out);
  return Status::Ok();
}

}  // namespace splam
