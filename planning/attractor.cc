#include "planning/attractor.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "factors/angle.h"
#include "factors/range_bearing_factor.h"

namespace splam {
namespace {
using Jet5 = ceres::Jet<double, 5>;
}  // namespace

bool AttractorOptions::IsValid(std::string* error) const {
  if (!std::isfinite(distance_m)) {
    *error = "attractor distance must be finite";
    return false;
  }
  if (!(explored_margin_sigma >= 0.0) ||
      !std::isfinite(explored_margin_sigma)) {
    *error = "explored margin (sigma) must be finite and >= 0";
    return false;
  }
  if (!(grid_spacing_factor > 0.0) || !std::isfinite(grid_spacing_factor)) {
    *error = "grid spacing factor must be finite and > 0";
    return false;
  }
  if (anchor_steps < 0) {
    *error = "anchor steps must be >= 0";
    return false;
  }
  return thresholds.IsValid(error);
}

int RemoveExplored(const AttractorOptions& options, const PointSensor& sensor,
                   const Eigen::Vector3d& pose, ExplorationGrid* grid,
                   double margin_m) {
  PointSensor shortened = sensor;
  shortened.max_range_m = std::max(0.0, sensor.max_range_m - margin_m);
  return options.explored_needs_fov
             ? grid->RemoveSeen(pose, shortened)
             : grid->RemoveInRange(pose.head<2>(), shortened.max_range_m);
}

Eigen::Vector2d PlaceAttractor(const Eigen::Vector3d& pose,
                               const Eigen::Vector2d& reference,
                               double distance_m) {
  const Eigen::Vector2d d = reference - pose.head<2>();
  const double n = d.norm();
  if (!(n > 0.0)) return reference;
  return pose.head<2>() + distance_m * d / n;
}

Eigen::Vector2d PlaceReachableAttractor(const Eigen::Vector3d& pose,
                                        const Eigen::Vector2d& reference,
                                        double distance_m,
                                        double max_bearing_rad) {
  const Eigen::Vector2d d = reference - pose.head<2>();
  if (!(d.norm() > 0.0)) return reference;
  const double bearing = WrapAngle(std::atan2(d(1), d(0)) - pose(2));
  if (!(max_bearing_rad < kPi) || std::abs(bearing) <= max_bearing_rad) {
    return PlaceAttractor(pose, reference, distance_m);
  }
  const double a = pose(2) + std::copysign(max_bearing_rad, bearing);
  return pose.head<2>() +
         distance_m * Eigen::Vector2d(std::cos(a), std::sin(a));
}

Status BuildArtificialState(const SlamPrediction& real, ActiveMode mode,
                            const Eigen::Vector2d& attractor, int feature,
                            const PointSensor& sensor,
                            SlamPrediction* artificial) {
  const int n = static_cast<int>(real.mean.size());
  const int J = (n - 3) / 2;
  if (!attractor.allFinite()) return Status::Error("attractor is not finite");
  if (mode == ActiveMode::kExplore) {
    // Eq. 4.19: initialise a new point feature "observed" at the attractor.
    const Eigen::Vector3d pose = real.mean.head<3>();
    const Eigen::Vector2d d = attractor - pose.head<2>();
    const double range = d.norm();
    const double bearing = std::atan2(d(1), d(0)) - pose(2);
    Vector3<Jet5> p;
    for (int i = 0; i < 3; ++i) p(i) = Jet5(pose(i), i);
    const Vector2<Jet5> w =
        RangeBearingToWorld<Jet5>(p, Jet5(range, 3), Jet5(bearing, 4));
    Eigen::Matrix<double, 2, 3> Gx;
    Eigen::Matrix2d Gz;
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) Gx(r, c) = w(r).v(c);
      for (int c = 0; c < 2; ++c) Gz(r, c) = w(r).v(3 + c);
    }
    const Eigen::Matrix2d P_new =
        Gx * real.covariance.topLeftCorner<3, 3>() * Gx.transpose() +
        Gz * sensor.Covariance() * Gz.transpose();
    SlamPrediction out;
    out.mean.resize(n + 2);
    out.mean.head(n) = real.mean;
    out.mean.tail<2>() = attractor;
    out.covariance = Eigen::MatrixXd::Zero(n + 2, n + 2);
    out.covariance.topLeftCorner(n, n) = real.covariance;
    out.covariance.bottomRightCorner<2, 2>() =
        0.5 * (P_new + P_new.transpose());
    out.observations = 0;
    *artificial = std::move(out);
    return Status::Ok();
  }
  if (mode == ActiveMode::kImproveLocalisation ||
      mode == ActiveMode::kImproveMap) {
    if (feature < 0 || feature >= J) {
      return Status::Error("attractor: feature index " +
                           std::to_string(feature) + " out of range [0, " +
                           std::to_string(J) + ")");
    }
    // Eq. 4.20: only the selected feature's mean moves; P is kept.
    SlamPrediction out = real;
    out.mean.segment<2>(3 + 2 * feature) = attractor;
    out.observations = 0;
    *artificial = std::move(out);
    return Status::Ok();
  }
  return Status::Error("attractor: no mode");
}

AttractorMpcPlanner::AttractorMpcPlanner(ActiveSlamSetup setup,
                                         AttractorOptions options)
    : setup_(std::move(setup)),
      options_(options),
      mpc_(setup_),
      machine_(options.thresholds, setup_.sensor),
      grid_(setup_.world_half_size_m,
            options.grid_spacing_factor *
                (std::isfinite(setup_.sensor.max_range_m)
                     ? setup_.sensor.max_range_m
                     : setup_.world_half_size_m)) {}

Status AttractorMpcPlanner::Plan(const Belief& belief,
                                 const PlanningConstraints& constraints,
                                 PlanResult* result) {
  std::string error;
  if (!options_.IsValid(&error)) return Status::Error("attractor: " + error);
  SlamPrediction real;
  Status s = PredictionFromBelief(belief, &real);
  if (!s.ok()) return s;
  has_attractor_ = false;
  if (!options_.enabled) {
    last_state_ = real;
    return mpc_.Plan(belief, constraints, result);
  }
  const ModeInput input = ModeInputFromState(real);
  RemoveExplored(
      options_, setup_.sensor, real.mean.head<3>(), &grid_,
      options_.explored_margin_sigma * std::sqrt(input.robot_max_eigenvalue));
  if (step_ < options_.anchor_steps) {
    ++step_;
    last_state_ = real;
    return mpc_.Plan(belief, constraints, result);
  }
  const ModeDecision& d = machine_.Step(step_++, input, grid_);
  if (d.mode == ActiveMode::kNone) {
    last_state_ = real;
    return mpc_.Plan(belief, constraints, result);
  }
  const double distance = options_.distance_m > 0.0
                              ? options_.distance_m
                              : (std::isfinite(setup_.sensor.max_range_m)
                                     ? setup_.sensor.max_range_m
                                     : setup_.world_half_size_m);
  const Eigen::Vector3d pose = real.mean.head<3>();
  if (options_.keep_reachable) {
    // In view now, and in range for every branch (thesis L1130).
    const double travel = setup_.eets.horizon * setup_.dt_s * setup_.speed_mps;
    attractor_ = PlaceReachableAttractor(
        pose, d.reference, std::max(0.5 * distance, distance - travel),
        setup_.sensor.fov_half_angle_rad);
  } else {
    attractor_ = PlaceAttractor(pose, d.reference, distance);
  }
  SlamPrediction artificial;
  s = BuildArtificialState(real, d.mode, attractor_, d.feature, setup_.sensor,
                           &artificial);
  if (!s.ok()) return s;
  has_attractor_ = true;
  Belief planning_belief;
  planning_belief.agent_states.push_back(artificial.mean.head<3>());
  const int J = (static_cast<int>(artificial.mean.size()) - 3) / 2;
  for (int j = 0; j < J; ++j) {
    planning_belief.feature_means.push_back(
        artificial.mean.segment<2>(3 + 2 * j));
  }
  planning_belief.joint_covariance = artificial.covariance;
  last_state_ = std::move(artificial);
  // The attractor is not an obstacle: constraints are the real features'.
  return mpc_.Plan(planning_belief, constraints, result);
}

const PlannerRegistry<ActivePlannerSetup>& ActiveSlamPlanners() {
  static const PlannerRegistry<ActivePlannerSetup> registry = [] {
    PlannerRegistry<ActivePlannerSetup> registry;
    PlannerRegistry<ActivePlannerSetup>* r = &registry;
    r->Register("mpc", [](const ActivePlannerSetup& s) {
      return std::unique_ptr<Planner>(new PointMpcPlanner(s.slam));
    });
    r->Register("random", [](const ActivePlannerSetup& s) {
      return std::unique_ptr<Planner>(new RandomControlPlanner(s.slam));
    });
    r->Register("fixed", [](const ActivePlannerSetup& s) {
      return std::unique_ptr<Planner>(new FixedControlPlanner(s.slam));
    });
    r->Register("mpc+attractor", [](const ActivePlannerSetup& s) {
      return std::unique_ptr<Planner>(
          new AttractorMpcPlanner(s.slam, s.attractor));
    });
    return registry;
  }();
  return registry;
}

}  // namespace splam
