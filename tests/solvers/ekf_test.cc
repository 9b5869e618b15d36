// Tests of solvers/ekf: the linear-Gaussian toy equals the closed-form Kalman
// filter; prediction adds Q only while moving; innovation covariances and
// initialisation use the right Jacobians (checked against central
// differences of the factors/ models); EKF and batch smoothing agree on a
// short low-noise run; robot-pose NEES is consistent on simulated points;
// nearest-neighbour association finds the true landmarks and keeps one line
// across the alpha = +-pi seam; bad input leaves the state untouched.
#include "solvers/ekf.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "datasets/initial_guess.h"
#include "datasets/point_world_simulator.h"
#include "datasets/simulated_controls.h"
#include "factors/chi_square.h"
#include "factors/line_factor.h"
#include "factors/point_factor.h"
#include "factors/range_bearing_factor.h"
#include "solvers/ekf_runner.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace {

constexpr uint32_t kSeed = 4242;

// The linear toy: heading 0 held exactly (no heading noise, no Q, omega = 0),
// robot-frame point observations z = p - t. Then the EKF is a Kalman filter
// and must equal one written out in closed form on the full state
// [x, y, p1, p2] with a diffuse prior (1e6 m^2) on the points.
TEST(Ekf, LinearGaussianToyEqualsClosedFormKalmanFilter) {
  EkfOptions options;
  options.motion_noise.sigma_v_mps = 0.1;
  options.motion_noise.sigma_omega_radps = 0.0;
  options.motion_noise.stabilising_noise_per_s = 0.0;
  Ekf ekf(options);
  Eigen::Matrix3d P0 = Eigen::Matrix3d::Zero();
  P0(0, 0) = 0.02;
  P0(1, 1) = 0.03;
  P0(0, 1) = P0(1, 0) = 0.005;
  ASSERT_TRUE(ekf.Initialize(Eigen::Vector3d(1.0, 2.0, 0.0), P0).ok());

  // Closed-form KF: state s = [x, y, p1x, p1y, p2x, p2y].
  Eigen::VectorXd s = Eigen::VectorXd::Zero(6);
  s(0) = 1.0;
  s(1) = 2.0;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(6, 6);
  P.topLeftCorner<2, 2>() = P0.topLeftCorner<2, 2>();
  const double diffuse = 1e6;
  P.bottomRightCorner<4, 4>() = diffuse * Eigen::Matrix4d::Identity();
  // Prior means at the truth (any value works; this one keeps the prior's
  // pull, |error| * P / diffuse, near 1e-8).
  s.segment<2>(2) = Eigen::Vector2d(4.0, 3.0);
  s.segment<2>(4) = Eigen::Vector2d(6.0, -1.0);

  std::mt19937 rng(kSeed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Matrix2d R;
  R << 0.04, 0.01, 0.01, 0.05;
  const Eigen::Matrix2d R_chol = R.llt().matrixL();
  const Eigen::Vector2d p_true[2] = {{4.0, 3.0}, {6.0, -1.0}};
  const double dt = 0.5;
  for (int k = 0; k < 12; ++k) {
    const double v = 0.4 + 0.05 * k;
    if (k > 0) {
      ASSERT_TRUE(ekf.Predict({v, 0.0, dt}).ok());
      // x' = x + v dt, Q_x = (dt sigma_v)^2.
      s(0) += v * dt;
      P(0, 0) += dt * dt * 0.01;
    }
    std::vector<EkfObservation> obs;
    std::vector<int> seen;
    for (int j = 0; j < 2; ++j) {
      if (k < 2 && j == 1) continue;  // landmark 2 appears at k = 2
      EkfObservation o;
      o.kind = EdgeKind::kPoint;
      o.landmark = 10 + j;
      o.covariance = R;
      o.z = p_true[j] - Eigen::Vector2d(1.0 + 0.3 * k, 2.0) +
            R_chol * Eigen::Vector2d(n01(rng), n01(rng));
      obs.push_back(o);
      seen.push_back(j);
    }
    ASSERT_TRUE(ekf.Update(obs).ok());
    // KF update, stacked, standard form.
    const int m = 2 * static_cast<int>(seen.size());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m, 6);
    Eigen::VectorXd z(m);
    Eigen::MatrixXd Rs = Eigen::MatrixXd::Zero(m, m);
    for (size_t r = 0; r < seen.size(); ++r) {
      H.block<2, 2>(2 * r, 0) = -Eigen::Matrix2d::Identity();
      H.block<2, 2>(2 * r, 2 + 2 * seen[r]) = Eigen::Matrix2d::Identity();
      z.segment<2>(2 * r) = obs[r].z;
      Rs.block<2, 2>(2 * r, 2 * r) = R;
    }
    const Eigen::MatrixXd S = H * P * H.transpose() + Rs;
    const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
    s += K * (z - H * s);
    P = (Eigen::MatrixXd::Identity(6, 6) - K * H) * P;
    P = 0.5 * (P + P.transpose());
  }
  ASSERT_EQ(ekf.NumFeatures(), 2);
  EXPECT_EQ(ekf.Pose()(2), 0.0);
  // The diffuse prior differs from exact initialisation by O(P^2 / 1e6).
  const double tol = 1e-7;
  EXPECT_NEAR(ekf.Pose()(0), s(0), tol);
  EXPECT_NEAR(ekf.Pose()(1), s(1), tol);
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR((ekf.Feature(10 + j) - s.segment<2>(2 + 2 * j)).norm(), 0.0,
                tol);
  }
  // Covariance over [x, y, p1, p2] (EKF rows 0, 1, 3..6).
  const std::vector<int> map = {0, 1, 3, 4, 5, 6};
  for (int a = 0; a < 6; ++a) {
    for (int b = 0; b < 6; ++b) {
      EXPECT_NEAR(ekf.covariance()(map[a], map[b]), P(a, b), tol)
          << a << "," << b;
    }
  }
}

TEST(Ekf, StabilisingNoiseOnlyWhileMoving) {
  EkfOptions options;
  options.motion_noise.sigma_v_mps = 0.0;
  options.motion_noise.sigma_omega_radps = 0.0;
  options.motion_noise.stabilising_noise_per_s = 1e-3;
  Ekf ekf(options);
  ASSERT_TRUE(ekf.Initialize(Eigen::Vector3d::Zero(),
                             1e-4 * Eigen::Matrix3d::Identity())
                  .ok());
  ASSERT_TRUE(ekf.Predict({0.0, 0.0, 0.1}).ok());
  EXPECT_NEAR(
      (ekf.PoseCovariance() - 1e-4 * Eigen::Matrix3d::Identity()).norm(), 0.0,
      1e-15);
  ASSERT_TRUE(ekf.Predict({0.0, 0.2, 0.1}).ok());
  // Pure rotation: F = I (v = 0), so P grows by exactly q dt I.
  EXPECT_NEAR(
      (ekf.PoseCovariance() - 2e-4 * Eigen::Matrix3d::Identity()).norm(),
      0.0, 1e-15);
}

TEST(Ekf, PredictionMatchesUnicycleModelAndControlNoise) {
  EkfOptions options;
  options.motion_noise.sigma_v_mps = 0.1;
  options.motion_noise.sigma_omega_radps = 0.05;
  options.motion_noise.stabilising_noise_per_s = 0.0;
  Ekf ekf(options);
  ASSERT_TRUE(
      ekf.Initialize(Eigen::Vector3d(1, 2, 0.5), Eigen::Matrix3d::Zero()).ok());
  ASSERT_TRUE(ekf.Predict({1.0, 0.3, 0.2}).ok());
  const double th = 0.5 + 0.06;
  EXPECT_NEAR(ekf.Pose()(0), 1 + 0.2 * std::cos(th), 1e-12);
  EXPECT_NEAR(ekf.Pose()(1), 2 + 0.2 * std::sin(th), 1e-12);
  EXPECT_NEAR(ekf.Pose()(2), th, 1e-12);
  // Monte Carlo of the true model with noisy controls: covariance agrees to
  // first order (tiny noise so that second-order terms are negligible).
  std::mt19937 rng(kSeed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double v = 1.0 + 0.1 * n01(rng);
    const double w = 0.3 + 0.05 * n01(rng);
    const double h = 0.5 + w * 0.2;
    const Eigen::Vector3d d(1 + v * 0.2 * std::cos(h) - ekf.Pose()(0),
                            2 + v * 0.2 * std::sin(h) - ekf.Pose()(1), h - th);
    cov += d * d.transpose() / n;
  }
  // Sampling error of a variance with 20000 samples is ~1 % (sqrt(2/n)).
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(ekf.PoseCovariance()(i, i), cov(i, i), 0.05 * cov(i, i)) << i;
  }
}

// S from Predicted() against H P H^T + R with H by central differences of
// the factors/ model, for every feature kind, near the bearing seam too.
TEST(Ekf, InnovationCovarianceUsesTheModelJacobians) {
  for (EdgeKind kind :
       {EdgeKind::kPoint, EdgeKind::kRangeBearing, EdgeKind::kLine}) {
    EkfOptions options;
    Ekf ekf(options);
    Eigen::Matrix3d P0;
    P0 << 0.02, 0.003, 0.001, 0.003, 0.03, -0.002, 0.001, -0.002, 0.01;
    const Eigen::Vector3d pose(0.5, -0.3, 3.0);  // heading near pi
    ASSERT_TRUE(ekf.Initialize(pose, P0).ok());
    EkfObservation o;
    o.kind = kind;
    o.landmark = 7;
    o.z = kind == EdgeKind::kRangeBearing ? Eigen::Vector2d(3.0, 3.1)
                                          : Eigen::Vector2d(3.1, 2.5);
    Eigen::Matrix2d R;
    R << 0.01, 0.002, 0.002, 0.02;
    o.covariance = R;
    ASSERT_TRUE(ekf.Update({o}).ok());
    ASSERT_EQ(ekf.NumFeatures(), 1);

    auto h = [kind](const Eigen::Matrix<double, 5, 1>& x) -> Eigen::Vector2d {
      const Eigen::Vector3d p = x.head<3>();
      const Eigen::Vector2d f = x.tail<2>();
      if (kind == EdgeKind::kPoint) return ObservePoint(p, f);
      if (kind == EdgeKind::kRangeBearing) return ObserveRangeBearing(p, f);
      return ObserveLine(p, f);
    };
    const Eigen::Matrix<double, 5, 1> x0 = ekf.mean();
    Eigen::Matrix<double, 2, 5> H;
    const double eps = 1e-6;
    for (int c = 0; c < 5; ++c) {
      Eigen::Matrix<double, 5, 1> a = x0, b = x0;
      a(c) += eps;
      b(c) -= eps;
      const Eigen::Vector2d d = MeasurementInnovation(kind, h(a), h(b));
      H.col(c) = d / (2 * eps);
    }
    const Eigen::Matrix2d S_expected = H * ekf.covariance() * H.transpose() + R;
    Eigen::Vector2d z_hat;
    Eigen::Matrix2d S;
    ASSERT_TRUE(ekf.Predicted(7, kind, R, &z_hat, &S).ok());
    EXPECT_NEAR((S - S_expected).norm(), 0.0, 1e-7 * S.norm())
        << static_cast<int>(kind);
    // Initialisation is exact: the new feature reproduces its observation.
    EXPECT_NEAR(MeasurementInnovation(kind, o.z, z_hat).norm(), 0.0, 1e-9);

    // Initial feature covariance = G_x P0 G_x^T + G_z R G_z^T with G by
    // central differences of the inverse model.
    auto g = [kind](const Eigen::Matrix<double, 5, 1>& x) -> Eigen::Vector2d {
      const Eigen::Vector3d p = x.head<3>();
      const Eigen::Vector2d z = x.tail<2>();
      if (kind == EdgeKind::kPoint) return TransformPoint(p, z);
      if (kind == EdgeKind::kRangeBearing)
        return RangeBearingToWorld(p, z(0), z(1));
      return LineToWorld(p, z);
    };
    Eigen::Matrix<double, 5, 1> y0;
    y0 << pose, o.z;
    Eigen::Matrix<double, 2, 5> G;
    for (int c = 0; c < 5; ++c) {
      Eigen::Matrix<double, 5, 1> a = y0, b = y0;
      a(c) += eps;
      b(c) -= eps;
      Eigen::Vector2d d = g(a) - g(b);
      if (kind == EdgeKind::kLine) d(0) = WrapAngle(d(0));
      G.col(c) = d / (2 * eps);
    }
    Eigen::Matrix<double, 5, 5> C = Eigen::Matrix<double, 5, 5>::Zero();
    C.topLeftCorner<3, 3>() = P0;
    C.bottomRightCorner<2, 2>() = R;
    const Eigen::Matrix2d Pff = G * C * G.transpose();
    EXPECT_NEAR((ekf.FeatureCovariance(7) - Pff).norm(), 0.0, 1e-7)
        << static_cast<int>(kind);
    const Eigen::Matrix<double, 2, 3> Pfr = G.leftCols<3>() * P0;
    EXPECT_NEAR((ekf.covariance().block<2, 3>(3, 0) - Pfr).norm(), 0.0, 1e-7);
  }
}

TEST(Ekf, BadInputIsAnErrorAndLeavesTheStateUntouched) {
  Ekf ekf;
  ASSERT_TRUE(ekf.Initialize(Eigen::Vector3d::Zero(),
                             0.01 * Eigen::Matrix3d::Identity())
                  .ok());
  EkfObservation good;
  good.kind = EdgeKind::kRangeBearing;
  good.z = Eigen::Vector2d(2.0, 0.3);
  good.covariance = 0.01 * Eigen::Matrix2d::Identity();
  good.landmark = 1;
  ASSERT_TRUE(ekf.Update({good}).ok());
  const Eigen::VectorXd mean = ekf.mean();
  const Eigen::MatrixXd cov = ekf.covariance();

  EkfObservation nan = good;
  nan.landmark = 2;
  nan.z(0) = std::numeric_limits<double>::quiet_NaN();
  Status s = ekf.Update({good, nan});
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("observation 1"), std::string::npos)
      << s.message();
  EkfObservation bad_cov = good;
  bad_cov.covariance << 1, 2, 2, 1;
  EXPECT_FALSE(ekf.Update({bad_cov}).ok());
  EkfObservation wrong_kind = good;
  wrong_kind.kind = EdgeKind::kLine;  // landmark 1 is a point
  EXPECT_FALSE(ekf.Update({wrong_kind}).ok());
  EkfObservation no_id = good;
  no_id.landmark = -1;
  EXPECT_FALSE(ekf.Update({no_id}).ok());
  EXPECT_FALSE(ekf.Predict({1.0, 0.0, 0.0}).ok());
  EXPECT_FALSE(
      ekf.Predict({std::numeric_limits<double>::infinity(), 0.0, 0.1}).ok());
  Eigen::Matrix3d not_pd = Eigen::Matrix3d::Identity();
  not_pd(2, 2) = -1;
  EXPECT_FALSE(ekf.PredictRelative(Eigen::Vector3d(1, 0, 0), not_pd).ok());
  EXPECT_EQ(ekf.mean(), mean);
  EXPECT_EQ(ekf.covariance(), cov);
}

// Simulated point world -> EKF steps with per-control prediction.
std::vector<EkfStep> StepsOf(const PointWorldRun& sim) {
  const auto controls = ControlsPerPose(sim.measured_controls, sim.pose_steps);
  std::vector<EkfStep> steps;
  Status s = GraphToEkfSteps(sim.graph, &controls, &steps);
  EXPECT_TRUE(s.ok()) << s.message();
  return steps;
}

// On a short run with small noise the EKF and the batch optimum agree to a
// small fraction of the EKF's own standard deviation.
TEST(Ekf, AgreesWithBatchSmoothingOnAShortLowNoiseRun) {
  PointWorldOptions world;
  world.steps = 200;
  world.sigma_v_mps = 0.005;
  world.sigma_omega_radps = 0.1 * kPi / 180.0;
  world.sigma_range_m = 0.005;
  world.sigma_bearing_rad = 0.1 * kPi / 180.0;
  PointWorldRun sim;
  ASSERT_TRUE(SimulatePointWorld(world, kSeed, &sim).ok());
  EkfOptions options;
  options.motion_noise = world.OdometryNoise();
  Ekf ekf(options);
  ASSERT_TRUE(RunEkf(StepsOf(sim), sim.true_poses[0], Eigen::Matrix3d::Zero(),
                     &ekf, nullptr)
                  .ok());
  RunOptions run_options;
  Smoother smoother(run_options.smoother);
  RunSummary summary;
  Graph graph = sim.graph;
  ASSERT_TRUE(CompleteInitialGuess(&graph, nullptr).ok());
  const Status s = RunBatch(graph, run_options, &smoother, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  const PoseId last = sim.graph.poses.back().id;
  const Eigen::Vector3d d = ekf.Pose() - smoother.Pose(last);
  const Eigen::Matrix3d P = ekf.PoseCovariance();
  ASSERT_GT(P(0, 0), 0.0);
  EXPECT_LT(std::abs(d(0)), 0.2 * std::sqrt(P(0, 0)));
  EXPECT_LT(std::abs(d(1)), 0.2 * std::sqrt(P(1, 1)));
  EXPECT_LT(std::abs(WrapAngle(d(2))), 0.2 * std::sqrt(P(2, 2)));
  ASSERT_EQ(static_cast<int>(ekf.FeatureIds().size()),
            smoother.num_landmarks());
  for (LandmarkId id : ekf.FeatureIds()) {
    const Eigen::Vector2d e = ekf.Feature(id) - smoother.Landmark(id);
    const Eigen::Matrix2d C = ekf.FeatureCovariance(id);
    EXPECT_LT(e.dot(C.inverse() * e), 0.05) << id;
  }
  // And the smoother's marginal agrees with the EKF's covariance.
  Eigen::MatrixXd C;
  ASSERT_TRUE(smoother.MarginalCovariance({last}, {}, &C).ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(P(i, i), C(i, i), 0.1 * C(i, i)) << i;
  }
}

// Robot-pose NEES, averaged over runs, per step; its mean over the run must
// lie inside the two-sided 95 % chi-square bounds of one step.
TEST(Ekf, RobotPoseNeesIsConsistentOnSimulatedPoints) {
  const int runs = 25;
  PointWorldOptions world;
  world.steps = 400;
  std::vector<double> nees_sum;
  for (int r = 0; r < runs; ++r) {
    PointWorldRun sim;
    ASSERT_TRUE(SimulatePointWorld(world, kSeed + r, &sim).ok());
    EkfOptions options;
    options.motion_noise = world.OdometryNoise();
    Ekf ekf(options);
    nees_sum.resize(sim.graph.poses.size(), 0.0);
    ASSERT_TRUE(RunEkf(StepsOf(sim), sim.true_poses[0], Eigen::Matrix3d::Zero(),
                       &ekf, nullptr,
                       [&](int k, const Ekf& f) {
                         if (k == 0) return;
                         Eigen::Vector3d e = f.Pose() - sim.true_poses[k];
                         e(2) = WrapAngle(e(2));
                         nees_sum[k] += e.dot(f.PoseCovariance().inverse() * e);
                       })
                    .ok());
  }
  double anees = 0;
  for (size_t k = 1; k < nees_sum.size(); ++k) anees += nees_sum[k] / runs;
  anees /= static_cast<double>(nees_sum.size() - 1);
  const double low = ChiSquareQuantile(0.025, 3.0 * runs) / runs;
  const double high = ChiSquareQuantile(0.975, 3.0 * runs) / runs;
  RecordProperty("anees", std::to_string(anees));
  EXPECT_GT(anees, low);
  EXPECT_LT(anees, high);
}

// Unknown association: nearest neighbour with the 99.99 % gate recovers the
// simulator's landmark identities (one EKF feature per true landmark).
TEST(Ekf, NearestNeighbourAssociationRecoversTheTrueLandmarks) {
  PointWorldOptions world;
  world.steps = 400;
  PointWorldRun sim;
  ASSERT_TRUE(SimulatePointWorld(world, kSeed, &sim).ok());
  EkfOptions options;
  options.motion_noise = world.OdometryNoise();
  options.known_association = false;
  Ekf ekf(options);
  std::vector<EkfStep> steps = StepsOf(sim);
  std::map<LandmarkId, std::map<LandmarkId, int>> votes;  // true -> ekf
  for (size_t k = 0; k < steps.size(); ++k) {
    if (k == 0) {
      ASSERT_TRUE(
          ekf.Initialize(sim.true_poses[0], Eigen::Matrix3d::Zero()).ok());
    } else {
      for (const auto& u : steps[k].controls) ASSERT_TRUE(ekf.Predict(u).ok());
    }
    EkfUpdateSummary summary;
    ASSERT_TRUE(ekf.Update(steps[k].observations, &summary).ok());
    for (size_t i = 0; i < steps[k].observations.size(); ++i) {
      ++votes[steps[k].observations[i].landmark]
             [summary.landmark_of_observation[i]];
    }
  }
  EXPECT_EQ(ekf.NumFeatures(), static_cast<int>(sim.graph.landmarks.size()));
  int wrong = 0, total = 0;
  for (const auto& [truth, ekf_ids] : votes) {
    int best = 0;
    for (const auto& [id, n] : ekf_ids) {
      best = std::max(best, n);
      total += n;
    }
    for (const auto& [id, n] : ekf_ids) wrong += n;
    wrong -= best;
  }
  EXPECT_LE(wrong, total / 200) << wrong << " of " << total;
}

// A wall at alpha ~ pi seen by a robot whose heading jitters around 0: the
// robot-frame alpha jumps between +pi - eps and -pi + eps. One feature.
TEST(Ekf, LineAcrossThePiSeamStaysOneFeature) {
  EkfOptions options;
  options.known_association = false;
  options.motion_noise.sigma_v_mps = 0.01;
  options.motion_noise.sigma_omega_radps = 0.01;
  Ekf ekf(options);
  ASSERT_TRUE(ekf.Initialize(Eigen::Vector3d::Zero(),
                             1e-4 * Eigen::Matrix3d::Identity())
                  .ok());
  const Eigen::Vector2d wall(kPi, 2.0);  // x = -2
  std::mt19937 rng(kSeed);
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();
  int crossings = 0;
  double last_alpha = 0;
  for (int k = 0; k < 40; ++k) {
    const double omega = (k % 2 == 0 ? 0.02 : -0.02);
    truth = UnicycleStep<double>(truth, 0.0, omega, 0.1);
    ASSERT_TRUE(ekf.Predict({0.0, omega, 0.1}).ok());
    EkfObservation o;
    o.kind = EdgeKind::kLine;
    o.covariance << 1e-4, 0.0, 0.0, 1e-4;
    o.z = ObserveLine(truth, wall);
    o.z(0) = WrapAngle(o.z(0) + 0.01 * n01(rng));
    o.z(1) += 0.01 * n01(rng);
    if (k > 0 && o.z(0) * last_alpha < 0) ++crossings;
    last_alpha = o.z(0);
    ASSERT_TRUE(ekf.Update({o}).ok());
  }
  EXPECT_GT(crossings, 3);  // the seam was crossed, repeatedly
  EXPECT_EQ(ekf.NumFeatures(), 1);
  const Eigen::Vector2d f = ekf.Feature(ekf.FeatureIds()[0]);
  EXPECT_NEAR(std::abs(WrapAngle(f(0) - kPi)), 0.0, 0.05);
  EXPECT_NEAR(f(1), 2.0, 0.05);
}

}  // namespace
}  // namespace splam
