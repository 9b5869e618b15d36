#include "datasets/point_world_simulator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstring>
#include <iostream>
#include <set>
#include <vector>

#include "datasets/initial_guess.h"
#include "factors/angle.h"
#include "factors/range_bearing_factor.h"
#include "factors/relative_pose_factor.h"
#include "factors/se2.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace {

using ::testing::HasSubstr;

// Stochastic checks compare a sample mean of n independent chi-square(k)
// values with k: the mean has standard deviation sqrt(2k / n), and every
// tolerance below is 4 of those (a false failure ~6e-5 per check). The seeds
// are fixed, so the tests are deterministic; the tolerance says how unusual a
// seed would have to be for a correct simulator to fail.
constexpr double kSigmas = 4.0;

double MeanTolerance(double dof, int n) {
  return kSigmas * std::sqrt(2.0 * dof / n);
}

PointWorldRun Simulate(const PointWorldOptions& options, uint32_t seed) {
  PointWorldRun run;
  const Status s = SimulatePointWorld(options, seed, &run);
  EXPECT_TRUE(s.ok()) << s.message();
  return run;
}

// NEES of one odometry edge against the true poses: e = Between(z, T_a_b
// true) (the relative-pose factor's error), e^T Omega e.
double OdometryNees(const PointWorldRun& run, const Edge& e,
                    const Eigen::Matrix3d& information) {
  const Eigen::Vector3d error = RelativePoseError<double>(
      run.true_poses[e.pose], run.true_poses[e.other], e.measurement);
  return error.dot(information * error);
}

struct OdometryStats {
  int n = 0;
  double mean_nees = 0;          ///< with the edges' information.
  double mean_nees_frame_a = 0;  ///< with Lambda^-1, not rotated into frame b.
  Eigen::Vector3d mean_whitened = Eigen::Vector3d::Zero();
};

OdometryStats MeasureOdometry(const PointWorldRun& run,
                              const PointWorldOptions& options) {
  OdometryStats stats;
  for (const Edge& e : run.graph.edges) {
    if (e.kind != EdgeKind::kRelativePose) continue;
    ++stats.n;
    stats.mean_nees += OdometryNees(run, e, e.information);
    const Eigen::Vector3d error = RelativePoseError<double>(
        run.true_poses[e.pose], run.true_poses[e.other], e.measurement);
    stats.mean_whitened +=
        Eigen::Matrix3d(e.information.llt().matrixU()) * error;
    // Lambda recomputed from the measured controls of this edge.
    const int first = run.pose_steps[e.pose];
    const int last = run.pose_steps[e.other];
    const std::vector<UnicycleControl> segment(
        run.measured_controls.begin() + first,
        run.measured_controls.begin() + last);
    const RelativePoseWithCovariance odometry =
        IntegrateOdometry(segment, options.OdometryNoise());
    stats.mean_nees_frame_a +=
        OdometryNees(run, e, odometry.covariance.inverse());
  }
  stats.mean_nees /= stats.n;
  stats.mean_nees_frame_a /= stats.n;
  stats.mean_whitened /= stats.n;
  return stats;
}

PointWorldOptions LongRun() {
  PointWorldOptions options;
  options.steps = 20000;  // 4000 odometry edges, ~30000 observations.
  return options;
}

TEST(PointWorldOptionsTest, DefaultsAreValid) {
  std::string error;
  EXPECT_TRUE(PointWorldOptions().IsValid(&error)) << error;
  EXPECT_TRUE(PointWorldOptions().IsValid(nullptr));
}

TEST(PointWorldOptionsTest, RejectsBadOptions) {
  struct Case {
    const char* expected;
    void (*change)(PointWorldOptions*);
  };
  const Case cases[] = {
      {"world_size_m", [](PointWorldOptions* o) { o->world_size_m = 0; }},
      {"num_landmarks", [](PointWorldOptions* o) { o->num_landmarks = -1; }},
      {"start_pose", [](PointWorldOptions* o) { o->start_pose(0) = 10.0; }},
      {"start_pose", [](PointWorldOptions* o) { o->start_pose(2) = NAN; }},
      {"steps", [](PointWorldOptions* o) { o->steps = 0; }},
      {"dt_s", [](PointWorldOptions* o) { o->dt_s = -0.1; }},
      {"turning radius",
       [](PointWorldOptions* o) { o->waypoint_reached_m = 0.5; }},
      {"does not fit", [](PointWorldOptions* o) { o->circuit_radius_m = 8; }},
      {"stabilising_noise_per_s",
       [](PointWorldOptions* o) { o->stabilising_noise_per_s = 0; }},
      {"observation_every_steps",
       [](PointWorldOptions* o) { o->observation_every_steps = 0; }},
      {"max_range_m", [](PointWorldOptions* o) { o->max_range_m = 0.05; }},
      {"field_of_view",
       [](PointWorldOptions* o) { o->field_of_view_half_angle_rad = 4.0; }},
      {"sigma_range_m", [](PointWorldOptions* o) { o->sigma_range_m = 0; }},
      {"sigma_v_mps", [](PointWorldOptions* o) { o->sigma_v_mps = -1; }},
  };
  for (const Case& c : cases) {
    PointWorldOptions options;
    c.change(&options);
    std::string error;
    EXPECT_FALSE(options.IsValid(&error)) << c.expected;
    EXPECT_THAT(error, HasSubstr(c.expected));
    PointWorldRun run;
    const Status s = SimulatePointWorld(options, 1, &run);
    EXPECT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr(c.expected));
  }
  EXPECT_FALSE(SimulatePointWorld(PointWorldOptions(), 1, nullptr).ok());
}

TEST(PointWorldSimulatorTest, GraphStructure) {
  PointWorldOptions options;
  options.steps = 1003;  // not a multiple of K: a last, shorter segment.
  options.start_pose = Eigen::Vector3d(1.0, -2.0, 0.3);
  const PointWorldRun run = Simulate(options, 7);
  const Graph& g = run.graph;

  ASSERT_EQ(g.poses.size(), 1003u / 5 + 2);
  ASSERT_EQ(run.true_poses.size(), g.poses.size());
  ASSERT_EQ(run.pose_steps.size(), g.poses.size());
  ASSERT_EQ(run.measured_controls.size(), 1003u);
  ASSERT_EQ(run.commanded_controls.size(), 1003u);
  for (size_t i = 0; i < g.poses.size(); ++i) {
    EXPECT_EQ(g.poses[i].id, static_cast<PoseId>(i));
    EXPECT_EQ(g.poses[i].has_initial, i == 0);
    EXPECT_EQ(run.pose_steps[i], i + 1 < g.poses.size() ? 5 * int(i) : 1003);
  }
  EXPECT_EQ(g.poses[0].initial, options.start_pose);
  EXPECT_EQ(run.true_poses[0], options.start_pose);

  ASSERT_EQ(run.true_landmarks.size(), 30u);
  LandmarkId expected_id = kPointWorldLandmarkIdBase;
  for (const auto& [id, p] : run.true_landmarks) {
    EXPECT_EQ(id, expected_id++);
    EXPECT_LE(std::abs(p(0)), 10.0);
    EXPECT_LE(std::abs(p(1)), 10.0);
  }
  std::set<LandmarkId> vertices;
  for (const LandmarkVertex& l : g.landmarks) {
    EXPECT_FALSE(l.has_initial);
    EXPECT_EQ(l.kind, LandmarkKind::kPoint);
    EXPECT_TRUE(run.true_landmarks.count(l.id));
    EXPECT_TRUE(vertices.insert(l.id).second) << "duplicate " << l.id;
  }

  // Edges in time order: odometry i-1 -> i, then the observations of pose i;
  // landmark vertices in order of first observation.
  PoseId current = 0;
  int odometry = 0;
  std::vector<LandmarkId> first_seen;
  std::set<LandmarkId> seen;
  for (const Edge& e : g.edges) {
    if (e.kind == EdgeKind::kRelativePose) {
      EXPECT_EQ(e.pose, current);
      EXPECT_EQ(e.other, current + 1);
      current = e.other;
      ++odometry;
    } else {
      ASSERT_EQ(e.kind, EdgeKind::kRangeBearing);
      EXPECT_EQ(e.pose, current);
      EXPECT_TRUE(vertices.count(e.other));
      if (seen.insert(e.other).second) first_seen.push_back(e.other);
      EXPECT_DOUBLE_EQ(e.information(0, 0), 1.0 / (0.05 * 0.05));
      EXPECT_DOUBLE_EQ(e.information(1, 1), std::pow(180.0 / kPi, 2));
      EXPECT_EQ(e.information(0, 1), 0.0);
      EXPECT_EQ(e.information(1, 0), 0.0);
    }
  }
  EXPECT_EQ(odometry, static_cast<int>(g.poses.size()) - 1);
  ASSERT_EQ(first_seen.size(), g.landmarks.size());
  for (size_t i = 0; i < first_seen.size(); ++i) {
    EXPECT_EQ(g.landmarks[i].id, first_seen[i]);
  }

  // Measured = commanded + noise; commanded speed constant, turn bounded.
  for (size_t k = 0; k < run.commanded_controls.size(); ++k) {
    EXPECT_EQ(run.commanded_controls[k].v_mps, 0.5);
    EXPECT_LE(std::abs(run.commanded_controls[k].omega_radps), 0.6);
    EXPECT_EQ(run.measured_controls[k].dt_s, 0.1);
    EXPECT_NE(run.measured_controls[k].v_mps, 0.5);
  }
}

bool SameEdges(const Graph& a, const Graph& b) {
  if (a.edges.size() != b.edges.size()) return false;
  for (size_t i = 0; i < a.edges.size(); ++i) {
    const Edge& x = a.edges[i];
    const Edge& y = b.edges[i];
    if (x.kind != y.kind || x.pose != y.pose || x.other != y.other) {
      return false;
    }
    // Bit for bit (memcmp: -0.0 vs 0.0 and NaN would count as different).
    if (std::memcmp(x.measurement.data(), y.measurement.data(),
                    sizeof(double) * 3) != 0 ||
        std::memcmp(x.information.data(), y.information.data(),
                    sizeof(double) * 9) != 0) {
      return false;
    }
  }
  return true;
}

TEST(PointWorldSimulatorTest, SameSeedSameRunBitForBit) {
  const PointWorldOptions options;
  const PointWorldRun a = Simulate(options, 42);
  const PointWorldRun b = Simulate(options, 42);
  EXPECT_EQ(a.graph.source, b.graph.source);
  ASSERT_EQ(a.graph.poses.size(), b.graph.poses.size());
  for (size_t i = 0; i < a.graph.poses.size(); ++i) {
    EXPECT_EQ(a.graph.poses[i].id, b.graph.poses[i].id);
    EXPECT_EQ(a.graph.poses[i].has_initial, b.graph.poses[i].has_initial);
    EXPECT_EQ(a.graph.poses[i].initial, b.graph.poses[i].initial);
    EXPECT_EQ(0, std::memcmp(a.true_poses[i].data(), b.true_poses[i].data(),
                             sizeof(double) * 3));
  }
  ASSERT_EQ(a.graph.landmarks.size(), b.graph.landmarks.size());
  for (size_t i = 0; i < a.graph.landmarks.size(); ++i) {
    EXPECT_EQ(a.graph.landmarks[i].id, b.graph.landmarks[i].id);
  }
  EXPECT_TRUE(SameEdges(a.graph, b.graph));
  EXPECT_EQ(a.true_landmarks, b.true_landmarks);
  ASSERT_EQ(a.measured_controls.size(), b.measured_controls.size());
  for (size_t k = 0; k < a.measured_controls.size(); ++k) {
    EXPECT_EQ(a.measured_controls[k].v_mps, b.measured_controls[k].v_mps);
    EXPECT_EQ(a.measured_controls[k].omega_radps,
              b.measured_controls[k].omega_radps);
  }
}

TEST(PointWorldSimulatorTest, DifferentSeedDifferentRun) {
  const PointWorldOptions options;
  const PointWorldRun a = Simulate(options, 42);
  const PointWorldRun b = Simulate(options, 43);
  EXPECT_NE(a.true_landmarks, b.true_landmarks);
  EXPECT_FALSE(SameEdges(a.graph, b.graph));
  EXPECT_NE(a.measured_controls[0].v_mps, b.measured_controls[0].v_mps);
}

TEST(PointWorldSimulatorTest, StreamsAreIndependent) {
  // More landmarks: the same world otherwise, the same control noise.
  PointWorldOptions more;
  more.num_landmarks = 40;
  const PointWorldRun a = Simulate(PointWorldOptions(), 5);
  const PointWorldRun b = Simulate(more, 5);
  for (int j = 0; j < 30; ++j) {
    const LandmarkId id = kPointWorldLandmarkIdBase + j;
    EXPECT_EQ(a.true_landmarks.at(id), b.true_landmarks.at(id));
  }
  for (size_t k = 0; k < a.measured_controls.size(); ++k) {
    ASSERT_EQ(a.measured_controls[k].v_mps, b.measured_controls[k].v_mps);
  }
}

TEST(PointWorldSimulatorTest, OdometryErrorIsChiSquare3) {
  const PointWorldOptions options = LongRun();
  const PointWorldRun run = Simulate(options, 11);
  const OdometryStats stats = MeasureOdometry(run, options);
  std::cout << "[ stats    ] odometry NEES over " << stats.n
            << " edges: " << stats.mean_nees << " (expect 3 +- "
            << MeanTolerance(3, stats.n) << "); with Lambda^-1 not rotated "
            << "into the measured frame: " << stats.mean_nees_frame_a
            << "; mean whitened error " << stats.mean_whitened.transpose()
            << "\n";
  ASSERT_EQ(stats.n, 4000);
  EXPECT_NEAR(stats.mean_nees, 3.0, MeanTolerance(3, stats.n));
  // Each whitened component is N(0, 1): its mean has sd 1/sqrt(n).
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(stats.mean_whitened(i), 0.0, kSigmas / std::sqrt(stats.n));
  }
}

TEST(PointWorldSimulatorTest, WithoutTruthNoiseOdometryNeesIsLow) {
  // The header's claim: if the truth lacks Q, the estimator over-estimates
  // the odometry noise and the NEES is clearly below 3.
  PointWorldOptions options = LongRun();
  options.truth_has_stabilising_noise = false;
  const PointWorldRun run = Simulate(options, 11);
  const OdometryStats stats = MeasureOdometry(run, options);
  std::cout << "[ stats    ] odometry NEES without Q in the truth: "
            << stats.mean_nees << "\n";
  EXPECT_LT(stats.mean_nees, 3.0 - MeanTolerance(3, stats.n));
}

TEST(PointWorldSimulatorTest, RangeBearingInnovationIsChiSquare2) {
  const PointWorldRun run = Simulate(LongRun(), 12);
  int n = 0;
  double mean_nees = 0;
  for (const Edge& e : run.graph.edges) {
    if (e.kind != EdgeKind::kRangeBearing) continue;
    const Eigen::Vector2d h = ObserveRangeBearing<double>(
        run.true_poses[e.pose], run.true_landmarks.at(e.other));
    const Eigen::Vector2d innovation(e.measurement(0) - h(0),
                                     WrapAngle(e.measurement(1) - h(1)));
    mean_nees +=
        innovation.dot(e.information.topLeftCorner<2, 2>() * innovation);
    ++n;
  }
  mean_nees /= n;
  std::cout << "[ stats    ] range-bearing NEES over " << n
            << " observations: " << mean_nees << " (expect 2 +- "
            << MeanTolerance(2, n) << ")\n";
  ASSERT_GT(n, 10000);
  EXPECT_NEAR(mean_nees, 2.0, MeanTolerance(2, n));
}

// Every landmark whose true range and bearing are inside the sensor's limits
// is observed, and nothing else.
void ExpectObservesExactlyTheVisible(const PointWorldOptions& options,
                                     uint32_t seed) {
  const PointWorldRun run = Simulate(options, seed);
  std::vector<std::set<LandmarkId>> observed(run.graph.poses.size());
  for (const Edge& e : run.graph.edges) {
    if (e.kind == EdgeKind::kRangeBearing) observed[e.pose].insert(e.other);
  }
  int total = 0;
  for (size_t i = 0; i < run.graph.poses.size(); ++i) {
    std::set<LandmarkId> visible;
    for (const auto& [id, p_w] : run.true_landmarks) {
      // Independent of ObserveRangeBearing: by hand.
      const Eigen::Vector3d& x = run.true_poses[i];
      const double dx = p_w(0) - x(0);
      const double dy = p_w(1) - x(1);
      const double range = std::hypot(dx, dy);
      const double bearing = WrapAngle(std::atan2(dy, dx) - x(2));
      const bool inside =
          range >= options.min_range_m && range <= options.max_range_m &&
          std::abs(bearing) <= options.field_of_view_half_angle_rad;
      // Points on the boundary to rounding would make the test flaky.
      const double margin = 1e-9;
      if (std::abs(range - options.max_range_m) < margin ||
          std::abs(std::abs(bearing) - options.field_of_view_half_angle_rad) <
              margin) {
        continue;
      }
      if (inside) visible.insert(id);
      EXPECT_EQ(observed[i].count(id) > 0, inside)
          << "pose " << i << " landmark " << id << " range " << range
          << " bearing " << bearing;
    }
    total += static_cast<int>(visible.size());
  }
  EXPECT_GT(total, 0);
}

TEST(PointWorldSimulatorTest, ObservesOnlyWithinRangeAndFieldOfView) {
  ExpectObservesExactlyTheVisible(PointWorldOptions(), 3);
  PointWorldOptions narrow;
  narrow.max_range_m = 4.0;
  narrow.min_range_m = 1.0;
  narrow.field_of_view_half_angle_rad = kPi / 6.0;
  ExpectObservesExactlyTheVisible(narrow, 3);
  PointWorldOptions all_round;
  all_round.field_of_view_half_angle_rad = kPi;
  ExpectObservesExactlyTheVisible(all_round, 3);
}

TEST(PointWorldSimulatorTest, StaysInsideTheWorld) {
  double max_abs = 0;
  for (uint32_t seed = 0; seed < 20; ++seed) {
    const PointWorldRun run = Simulate(PointWorldOptions(), seed);
    for (const Eigen::Vector3d& x : run.true_poses) {
      max_abs = std::max({max_abs, std::abs(x(0)), std::abs(x(1))});
    }
  }
  const PointWorldRun run = Simulate(LongRun(), 1);
  for (const Eigen::Vector3d& x : run.true_poses) {
    max_abs = std::max({max_abs, std::abs(x(0)), std::abs(x(1))});
  }
  std::cout << "[ stats    ] largest |x| or |y| of the robot: " << max_abs
            << " m (world half-size 10 m)\n";
  // The circuit keeps the robot well inside: never within 1 m of the edge.
  EXPECT_LT(max_abs, 9.0);
}

TEST(PointWorldSimulatorTest, RevisitsLandmarksAfterLosingSight) {
  // A revisit: a landmark seen at pose i, then not seen for at least
  // kGap poses (kGap * K * dt = 10 s, 5 m of driving), then seen again.
  constexpr int kGap = 20;
  auto count_revisits = [](const PointWorldRun& run, int* landmarks) {
    std::map<LandmarkId, PoseId> last_seen;
    std::set<LandmarkId> revisited;
    int revisits = 0;
    for (const Edge& e : run.graph.edges) {
      if (e.kind != EdgeKind::kRangeBearing) continue;
      auto it = last_seen.find(e.other);
      if (it != last_seen.end() && e.pose - it->second > kGap) {
        ++revisits;
        revisited.insert(e.other);
      }
      last_seen[e.other] = e.pose;
    }
    *landmarks = static_cast<int>(revisited.size());
    return revisits;
  };
  int landmarks = 0;
  const int revisits =
      count_revisits(Simulate(PointWorldOptions(), 4), &landmarks);
  PointWorldOptions short_run;
  short_run.steps = 500;
  int landmarks_500 = 0;
  const int revisits_500 =
      count_revisits(Simulate(short_run, 4), &landmarks_500);
  std::cout << "[ stats    ] T=1000: " << revisits << " revisits of "
            << landmarks << " landmarks; T=500: " << revisits_500
            << " revisits of " << landmarks_500 << " landmarks\n";
  EXPECT_GE(landmarks, 5);
  EXPECT_GE(landmarks_500, 1);
}

// Batch smoothing of simulated runs: the optimum's cost and the estimate's
// errors must match their covariances (Monte Carlo over seeds).
TEST(PointWorldSimulatorTest, BatchSmootherIsConsistent) {
  PointWorldOptions options;
  options.steps = 500;
  constexpr int kRuns = 20;
  double mean_last_pose_nees = 0;
  double mean_first_landmark_nees = 0;
  double mean_all_pose_nees = 0;
  double mean_cost_z = 0;  // (2 cost - dof) / sqrt(2 dof), averaged.
  for (uint32_t seed = 100; seed < 100 + kRuns; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    PointWorldRun run = Simulate(options, seed);
    Graph graph = run.graph;
    ASSERT_TRUE(CompleteInitialGuess(&graph, nullptr).ok());
    Smoother smoother;
    RunSummary summary;
    const Status s = RunBatch(graph, RunOptions(), &smoother, &summary);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(summary.converged) << summary.message;

    // 2 * cost ~ chi-square(m - n): m residual dimensions, n free variable
    // dimensions (pose 0 is held constant: the gauge).
    int m = 0;
    for (const Edge& e : graph.edges) m += MeasurementDim(e.kind);
    const int n = 3 * (static_cast<int>(graph.poses.size()) - 1) +
                  2 * static_cast<int>(graph.landmarks.size());
    const double dof = m - n;
    mean_cost_z += (2.0 * summary.final_cost - dof) / std::sqrt(2.0 * dof);
    EXPECT_NEAR(2.0 * summary.final_cost, dof, kSigmas * std::sqrt(2.0 * dof));

    // NEES of the last pose and of the first landmark (one sample of each
    // per run, so the runs are independent samples).
    const PoseId last = graph.poses.back().id;
    const LandmarkId first_landmark = graph.landmarks.front().id;
    Eigen::MatrixXd covariance;
    ASSERT_TRUE(
        smoother.MarginalCovariance({last}, {first_landmark}, &covariance)
            .ok());
    const Eigen::Vector3d pose_truth = run.true_poses.back();
    Eigen::Vector3d pose_error = smoother.Pose(last) - pose_truth;
    pose_error(2) = WrapAngle(pose_error(2));
    mean_last_pose_nees += pose_error.dot(
        covariance.topLeftCorner<3, 3>().ldlt().solve(pose_error));
    const Eigen::Vector2d landmark_error =
        smoother.Landmark(first_landmark) -
        run.true_landmarks.at(first_landmark);
    mean_first_landmark_nees += landmark_error.dot(
        covariance.bottomRightCorner<2, 2>().ldlt().solve(landmark_error));

    // Informational: every pose's NEES (correlated within a run).
    std::vector<PoseId> all;
    for (const PoseVertex& p : graph.poses) {
      if (p.id != 0) all.push_back(p.id);
    }
    Eigen::MatrixXd joint;
    ASSERT_TRUE(smoother.MarginalCovariance(all, {}, &joint).ok());
    double sum = 0;
    for (size_t i = 0; i < all.size(); ++i) {
      Eigen::Vector3d err = smoother.Pose(all[i]) - run.true_poses[all[i]];
      err(2) = WrapAngle(err(2));
      sum += err.dot(joint.block<3, 3>(3 * i, 3 * i).ldlt().solve(err));
    }
    mean_all_pose_nees += sum / all.size();
  }
  mean_last_pose_nees /= kRuns;
  mean_first_landmark_nees /= kRuns;
  mean_all_pose_nees /= kRuns;
  mean_cost_z /= kRuns;
  std::cout << "[ stats    ] batch, " << kRuns
            << " runs of T=500: last-pose NEES " << mean_last_pose_nees
            << " (expect 3 +- " << MeanTolerance(3, kRuns)
            << "), first-landmark NEES " << mean_first_landmark_nees
            << " (expect 2 +- " << MeanTolerance(2, kRuns)
            << "), all-pose NEES " << mean_all_pose_nees
            << ", mean (2 cost - dof) / sqrt(2 dof) " << mean_cost_z << "\n";
  EXPECT_NEAR(mean_last_pose_nees, 3.0, MeanTolerance(3, kRuns));
  EXPECT_NEAR(mean_first_landmark_nees, 2.0, MeanTolerance(2, kRuns));
}

TEST(PointWorldSimulatorTest, IncrementalRunnerComposesThePoses) {
  // The graph's later poses have no initial value; RunIncremental composes
  // them and reaches the batch optimum.
  PointWorldOptions options;
  options.steps = 500;
  const PointWorldRun run = Simulate(options, 9);
  Smoother incremental;
  RunSummary inc;
  Status s = RunIncremental(run.graph, RunOptions(), &incremental, &inc);
  ASSERT_TRUE(s.ok()) << s.message();
  Graph graph = run.graph;
  ASSERT_TRUE(CompleteInitialGuess(&graph, nullptr).ok());
  Smoother batch;
  RunSummary bat;
  s = RunBatch(graph, RunOptions(), &batch, &bat);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(inc.final_cost, bat.final_cost, 1e-6 * bat.final_cost);
}

}  // namespace
}  // namespace splam
