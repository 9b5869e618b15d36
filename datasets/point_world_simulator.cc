#include "datasets/point_world_simulator.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <utility>

#include "factors/noise.h"
#include "factors/random.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

// Independent random streams, so that changing one part of the options (e.g.
// the number of landmarks) does not change the noise drawn elsewhere.
enum Stream : uint32_t {
  kLandmarkStream = 1,
  kWaypointStream = 2,
  kControlNoiseStream = 3,
  kSensorNoiseStream = 4,
  kTruthNoiseStream = 5,
};

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

UnicycleNoise PointWorldOptions::OdometryNoise() const {
  UnicycleNoise noise;
  noise.sigma_v_mps = sigma_v_mps;
  noise.sigma_omega_radps = sigma_omega_radps;
  noise.stabilising_noise_per_s = stabilising_noise_per_s;
  return noise;
}

bool PointWorldOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  const double half = 0.5 * world_size_m;
  if (!(Finite(world_size_m) && world_size_m > 0.0)) {
    os << "world_size_m must be positive, got " << world_size_m;
  } else if (num_landmarks < 0) {
    os << "num_landmarks must be >= 0, got " << num_landmarks;
  } else if (!start_pose.allFinite() || std::abs(start_pose(0)) >= half ||
             std::abs(start_pose(1)) >= half) {
    os << "start_pose must be finite and inside the world, got "
       << start_pose.transpose();
  } else if (steps < 1) {
    os << "steps must be >= 1, got " << steps;
  } else if (!(Finite(dt_s) && dt_s > 0.0)) {
    os << "dt_s must be positive, got " << dt_s;
  } else if (!(Finite(speed_mps) && speed_mps >= 0.0)) {
    os << "speed_mps must be >= 0, got " << speed_mps;
  } else if (num_waypoints < 3) {
    os << "num_waypoints must be >= 3, got " << num_waypoints;
  } else if (!(Finite(circuit_radius_m) && circuit_radius_m > 0.0)) {
    os << "circuit_radius_m must be positive, got " << circuit_radius_m;
  } else if (!(Finite(waypoint_jitter_m) && waypoint_jitter_m >= 0.0)) {
    os << "waypoint_jitter_m must be >= 0, got " << waypoint_jitter_m;
  } else if (!(Finite(heading_gain_per_s) && heading_gain_per_s > 0.0)) {
    os << "heading_gain_per_s must be positive, got " << heading_gain_per_s;
  } else if (!(Finite(max_omega_radps) && max_omega_radps > 0.0)) {
    os << "max_omega_radps must be positive, got " << max_omega_radps;
  } else if (!(Finite(waypoint_reached_m) &&
               waypoint_reached_m > speed_mps / max_omega_radps)) {
    // Inside its turning circle a waypoint could otherwise be orbited forever.
    os << "waypoint_reached_m must exceed the turning radius speed_mps / "
          "max_omega_radps = "
       << speed_mps / max_omega_radps << ", got " << waypoint_reached_m;
  } else if (circuit_radius_m + std::sqrt(2.0) * waypoint_jitter_m +
                 waypoint_reached_m + 2.0 * speed_mps / max_omega_radps >=
             half) {
    // A waypoint, the distance at which it counts as reached and one turning
    // circle's diameter of overshoot must fit inside the world.
    os << "the circuit does not fit in the world: circuit_radius_m + "
          "sqrt(2) * waypoint_jitter_m + waypoint_reached_m + 2 * speed_mps / "
          "max_omega_radps must be < world_size_m / 2 = "
       << half;
  } else if (!(Finite(sigma_v_mps) && sigma_v_mps >= 0.0 &&
               Finite(sigma_omega_radps) && sigma_omega_radps >= 0.0)) {
    os << "sigma_v_mps and sigma_omega_radps must be >= 0";
  } else if (!(Finite(stabilising_noise_per_s) &&
               stabilising_noise_per_s > 0.0)) {
    // q > 0 keeps every Lambda positive definite (one step of control noise
    // alone has rank 2).
    os << "stabilising_noise_per_s must be positive, got "
       << stabilising_noise_per_s;
  } else if (observation_every_steps < 1) {
    os << "observation_every_steps must be >= 1, got "
       << observation_every_steps;
  } else if (!(Finite(min_range_m) && min_range_m >= 0.0 &&
               Finite(max_range_m) && max_range_m > min_range_m)) {
    os << "need 0 <= min_range_m < max_range_m, got " << min_range_m << ", "
       << max_range_m;
  } else if (!(field_of_view_half_angle_rad > 0.0 &&
               field_of_view_half_angle_rad <= kPi)) {
    os << "field_of_view_half_angle_rad must be in (0, pi], got "
       << field_of_view_half_angle_rad;
  } else if (!(Finite(sigma_range_m) && sigma_range_m > 0.0 &&
               Finite(sigma_bearing_rad) && sigma_bearing_rad > 0.0)) {
    os << "sigma_range_m and sigma_bearing_rad must be positive";
  } else {
    return true;
  }
  if (error != nullptr) *error = "PointWorldOptions: " + os.str();
  return false;
}

Status SimulatePointWorld(const PointWorldOptions& options, uint32_t seed,
                          PointWorldRun* run) {
  if (run == nullptr) return Status::Error("SimulatePointWorld: null run");
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);

  PointWorldRun out;
  out.graph.source = "point_world(seed=" + std::to_string(seed) + ")";
  const double half = 0.5 * options.world_size_m;

  Rng landmark_rng(seed, kLandmarkStream);
  for (int j = 0; j < options.num_landmarks; ++j) {
    const double x = landmark_rng.Uniform(-half, half);
    const double y = landmark_rng.Uniform(-half, half);
    out.true_landmarks[kPointWorldLandmarkIdBase + j] = Eigen::Vector2d(x, y);
  }

  Rng waypoint_rng(seed, kWaypointStream);
  for (int i = 0; i < options.num_waypoints; ++i) {
    const double angle = kTwoPi * i / options.num_waypoints;
    const double jx = waypoint_rng.Uniform(-1.0, 1.0);
    const double jy = waypoint_rng.Uniform(-1.0, 1.0);
    out.waypoints.emplace_back(options.circuit_radius_m * std::cos(angle) +
                                   options.waypoint_jitter_m * jx,
                               options.circuit_radius_m * std::sin(angle) +
                                   options.waypoint_jitter_m * jy);
  }

  Rng control_rng(seed, kControlNoiseStream);
  Rng sensor_rng(seed, kSensorNoiseStream);
  Rng truth_rng(seed, kTruthNoiseStream);
  const UnicycleNoise noise = options.OdometryNoise();

  Eigen::Matrix2d rb_information = Eigen::Matrix2d::Zero();
  rb_information(0, 0) = 1.0 / (options.sigma_range_m * options.sigma_range_m);
  rb_information(1, 1) =
      1.0 / (options.sigma_bearing_rad * options.sigma_bearing_rad);

  std::map<LandmarkId, bool> landmark_added;

  // Adds graph pose `id` at the true pose and its observations.
  auto add_pose = [&](PoseId id, int step, const Eigen::Vector3d& T_w_true) {
    PoseVertex vertex;
    vertex.id = id;
    if (id == 0) {
      vertex.has_initial = true;
      vertex.initial = T_w_true;
    }
    out.graph.poses.push_back(vertex);
    out.true_poses.push_back(T_w_true);
    out.pose_steps.push_back(step);
    for (const auto& [landmark, p_w] : out.true_landmarks) {
      const Eigen::Vector2d h =
          ObserveRangeBearing<double>(T_w_true, Eigen::Vector2d(p_w));
      if (h(0) < options.min_range_m || h(0) > options.max_range_m ||
          std::abs(h(1)) > options.field_of_view_half_angle_rad) {
        continue;
      }
      const double range = h(0) + options.sigma_range_m * sensor_rng.Gaussian();
      const double bearing =
          WrapAngle(h(1) + options.sigma_bearing_rad * sensor_rng.Gaussian());
      if (!landmark_added[landmark]) {
        landmark_added[landmark] = true;
        LandmarkVertex lv;
        lv.id = landmark;
        lv.kind = LandmarkKind::kPoint;
        out.graph.landmarks.push_back(lv);
      }
      Edge edge;
      edge.kind = EdgeKind::kRangeBearing;
      edge.pose = id;
      edge.other = landmark;
      edge.measurement = Eigen::Vector3d(range, bearing, 0.0);
      edge.information.topLeftCorner<2, 2>() = rb_information;
      out.graph.edges.push_back(edge);
    }
  };

  Eigen::Vector3d T_w_true = options.start_pose;
  T_w_true(2) = WrapAngle(T_w_true(2));
  add_pose(0, 0, T_w_true);

  size_t waypoint = 0;
  std::vector<UnicycleControl> segment;  // measured controls since last pose.
  const double truth_sigma =
      std::sqrt(options.stabilising_noise_per_s * options.dt_s);
  for (int k = 0; k < options.steps; ++k) {
    // Commanded control: steer towards the current waypoint.
    Eigen::Vector2d to_target = out.waypoints[waypoint] - T_w_true.head<2>();
    if (to_target.norm() < options.waypoint_reached_m) {
      waypoint = (waypoint + 1) % out.waypoints.size();
      to_target = out.waypoints[waypoint] - T_w_true.head<2>();
    }
    const double heading_error =
        WrapAngle(std::atan2(to_target(1), to_target(0)) - T_w_true(2));
    UnicycleControl commanded;
    commanded.v_mps = options.speed_mps;
    commanded.omega_radps =
        std::clamp(options.heading_gain_per_s * heading_error,
                   -options.max_omega_radps, options.max_omega_radps);
    commanded.dt_s = options.dt_s;

    UnicycleControl measured = commanded;
    measured.v_mps += options.sigma_v_mps * control_rng.Gaussian();
    measured.omega_radps += options.sigma_omega_radps * control_rng.Gaussian();

    T_w_true = UnicycleStep<double>(T_w_true, commanded.v_mps,
                                    commanded.omega_radps, options.dt_s);
    // IntegrateOdometry adds Q exactly when the measured control moves.
    if (options.truth_has_stabilising_noise && measured.IsMoving()) {
      for (int i = 0; i < 3; ++i) {
        T_w_true(i) += truth_sigma * truth_rng.Gaussian();
      }
    }
    T_w_true(2) = WrapAngle(T_w_true(2));

    out.commanded_controls.push_back(commanded);
    out.measured_controls.push_back(measured);
    segment.push_back(measured);

    const int step = k + 1;
    if (step % options.observation_every_steps != 0 && step != options.steps) {
      continue;
    }
    const RelativePoseWithCovariance odometry =
        IntegrateOdometry(segment, noise);
    segment.clear();
    const PoseId b = static_cast<PoseId>(out.graph.poses.size());
    Status spd = ValidateSpd<3>(odometry.covariance, "odometry covariance");
    if (!spd.ok()) {
      return Status::Error(out.graph.source + ": edge " +
                           std::to_string(b - 1) + " -> " + std::to_string(b) +
                           ": " + spd.message());
    }
    const Eigen::Matrix3d information = RelativePoseFactorInformation(odometry);

    Edge edge;
    edge.kind = EdgeKind::kRelativePose;
    edge.pose = b - 1;
    edge.other = b;
    edge.measurement = odometry.T_a_b;
    edge.information = information;
    out.graph.edges.push_back(edge);
    add_pose(b, step, T_w_true);
  }

  *run = std::move(out);
  return Status::Ok();
}

}  // namespace splam
