// Tests of solvers/smoother_association: the chi-square gate with the
// smoother's marginal covariance, the exclusive rule, bad input, and a whole
// simulated run where nearest neighbour must find the simulator's landmarks.
#include "solvers/smoother_association.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "datasets/point_world_simulator.h"
#include "datasets/simulated_controls.h"
#include "factors/angle.h"
#include "factors/chi_square.h"
#include "factors/range_bearing_factor.h"
#include "solvers/estimator_comparison.h"

namespace splam {
namespace {

constexpr double kSigmaRange = 0.1;
constexpr double kSigmaBearing = 0.02;

Eigen::Matrix2d RangeBearingInformation() {
  return Eigen::Vector2d(1.0 / (kSigmaRange * kSigmaRange),
                         1.0 / (kSigmaBearing * kSigmaBearing))
      .asDiagonal();
}

Edge RangeBearingEdge(PoseId pose, double range, double bearing,
                      int source_line = 0) {
  Edge e;
  e.kind = EdgeKind::kRangeBearing;
  e.pose = pose;
  e.other = -1;  // unknown: the associator decides
  e.measurement = Eigen::Vector3d(range, bearing, 0.0);
  e.information.topLeftCorner<2, 2>() = RangeBearingInformation();
  e.source_line = source_line;
  return e;
}

// Pose 0 (the gauge) at the origin sees landmark 7 at (5, 0) and landmark 8
// at (0, 6); pose 1 is 1 m ahead through noisy odometry and composed.
class SmootherAssociationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(smoother_.AddPose(0, Eigen::Vector3d::Zero()).ok());
    ASSERT_TRUE(smoother_.SetPoseConstant(0).ok());
    ASSERT_TRUE(smoother_.AddLandmark(7, LandmarkKind::kPoint).ok());
    ASSERT_TRUE(smoother_.AddLandmark(8, LandmarkKind::kPoint).ok());
    ASSERT_TRUE(
        smoother_.AddRangeBearing(0, 7, 5.0, 0.0, RangeBearingInformation())
            .ok());
    ASSERT_TRUE(
        smoother_.AddRangeBearing(0, 8, 6.0, kPi / 2, RangeBearingInformation())
            .ok());
    smoother_.Update();
    ASSERT_TRUE(smoother_.AddPose(1, Eigen::Vector3d::Zero()).ok());
    const Eigen::Matrix3d odometry =
        Eigen::Vector3d(1 / 0.01, 1 / 0.01, 1 / 1e-4).asDiagonal();
    ASSERT_TRUE(
        smoother_
            .AddRelativePose(0, 1, Eigen::Vector3d(1.0, 0.0, 0.0), odometry)
            .ok());
    smoother_.Update();
  }

  // d^2 of a range-bearing observation z from pose 1 of landmark 7, with S
  // built here from the marginal covariance and a central-difference
  // Jacobian (not the associator's autodiff).
  double MahalanobisTo7(const Eigen::Vector2d& z) {
    Eigen::MatrixXd P;
    EXPECT_TRUE(smoother_.MarginalCovariance({1}, {7}, &P).ok());
    Eigen::Matrix<double, 5, 1> x;
    x << smoother_.Pose(1), smoother_.Landmark(7);
    auto h = [](const Eigen::Matrix<double, 5, 1>& v) {
      return ObserveRangeBearing<double>(Eigen::Vector3d(v.head<3>()),
                                         Eigen::Vector2d(v.tail<2>()));
    };
    Eigen::Matrix<double, 2, 5> J;
    for (int i = 0; i < 5; ++i) {
      Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
      d(i) = 1e-6;
      J.col(i) = (h(x + d) - h(x - d)) / 2e-6;
    }
    const Eigen::Matrix2d S =
        J * P * J.transpose() + RangeBearingInformation().inverse();
    Eigen::Vector2d nu = z - h(x);
    nu(1) = WrapAngle(nu(1));
    return nu.dot(S.inverse() * nu);
  }

  Smoother smoother_;
};

TEST_F(SmootherAssociationTest, GateUsesTheMarginalCovariance) {
  const double gate = ChiSquareQuantile(0.9999, 2.0);
  // Move the range until d^2 is 0.8 and 1.25 times the gate.
  auto range_at = [&](double target) {
    double lo = 4.0, hi = 8.0;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (MahalanobisTo7(Eigen::Vector2d(mid, 0.0)) < target ? lo : hi) = mid;
    }
    return lo;
  };
  const double inside = range_at(0.8 * gate);
  const double outside = range_at(1.25 * gate);
  ASSERT_GT(outside, inside);
  // The pose is uncertain (odometry sigma 0.1 m): the gate is wider than the
  // measurement noise alone would make it.
  EXPECT_GT(inside - 4.0, std::sqrt(0.8 * gate) * kSigmaRange * 1.2);

  SmootherAssociator associator(SmootherAssociationOptions(), 100);
  std::vector<Edge> edges = {RangeBearingEdge(1, inside, 0.0)};
  ASSERT_TRUE(associator.Associate(1, &smoother_, &edges).ok());
  ASSERT_EQ(edges.size(), 1u);
  EXPECT_EQ(edges[0].other, 7);
  edges = {RangeBearingEdge(1, outside, 0.0)};
  ASSERT_TRUE(associator.Associate(1, &smoother_, &edges).ok());
  ASSERT_EQ(edges.size(), 1u);
  EXPECT_EQ(edges[0].other, 100);  // a new landmark, first free id
  EXPECT_EQ(associator.stats().observations, 2);
  EXPECT_EQ(associator.stats().associated, 1);
  EXPECT_EQ(associator.stats().created, 1);
}

TEST_F(SmootherAssociationTest, NewIdsSkipTheSmoothersOwn) {
  SmootherAssociator associator(SmootherAssociationOptions(), 7);
  std::vector<Edge> edges = {RangeBearingEdge(1, 3.0, -2.0),
                             RangeBearingEdge(1, 2.0, 2.5)};
  ASSERT_TRUE(associator.Associate(1, &smoother_, &edges).ok());
  ASSERT_EQ(edges.size(), 2u);
  EXPECT_EQ(edges[0].other, 9);  // 7 and 8 are taken
  EXPECT_EQ(edges[1].other, 10);
}

TEST_F(SmootherAssociationTest,
       TwoObservationsOfOneLandmarkTheFartherIsDropped) {
  SmootherAssociator associator(SmootherAssociationOptions(), 100);
  // Both near landmark 7 (predicted range 4 m, bearing 0), the second closer.
  std::vector<Edge> edges = {RangeBearingEdge(1, 4.15, 0.01),
                             RangeBearingEdge(1, 4.02, 0.0),
                             RangeBearingEdge(1, 6.08, 1.736)};  // landmark 8
  ASSERT_TRUE(associator.Associate(1, &smoother_, &edges).ok());
  ASSERT_EQ(edges.size(), 2u);
  EXPECT_EQ(edges[0].measurement(0), 4.02);
  EXPECT_EQ(edges[0].other, 7);
  EXPECT_EQ(edges[1].other, 8);
  EXPECT_EQ(associator.stats().dropped, 1);
  EXPECT_EQ(associator.stats().associated, 2);
}

TEST_F(SmootherAssociationTest, CandidateRadiusLeavesFarLandmarksOut) {
  SmootherAssociationOptions options;
  options.candidate_radius_m = 0.5;
  SmootherAssociator associator(options, 100);
  // Inside the gate of landmark 7 (see GateUsesTheMarginalCovariance) but
  // 0.6 m from its estimate: no candidate, a new landmark.
  std::vector<Edge> edges = {RangeBearingEdge(1, 4.6, 0.0)};
  ASSERT_LT(MahalanobisTo7(Eigen::Vector2d(4.6, 0.0)),
            ChiSquareQuantile(0.9999, 2.0));
  ASSERT_TRUE(associator.Associate(1, &smoother_, &edges).ok());
  EXPECT_EQ(edges[0].other, 100);
  options.candidate_radius_m = 1.0;
  SmootherAssociator wider(options, 100);
  edges = {RangeBearingEdge(1, 4.6, 0.0)};
  ASSERT_TRUE(wider.Associate(1, &smoother_, &edges).ok());
  EXPECT_EQ(edges[0].other, 7);
}

TEST_F(SmootherAssociationTest, BadInputIsAnErrorAndChangesNothing) {
  SmootherAssociator associator(SmootherAssociationOptions(), 100);
  std::vector<Edge> good = {RangeBearingEdge(1, 4.0, 0.0)};
  ASSERT_TRUE(associator.Associate(1, &smoother_, &good).ok());
  const SmootherAssociationStats before = associator.stats();
  auto expect_error = [&](std::vector<Edge> edges, PoseId pose,
                          const std::string& needle) {
    const std::vector<Edge> copy = edges;
    const Status s = associator.Associate(pose, &smoother_, &edges);
    ASSERT_FALSE(s.ok()) << needle;
    EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
    ASSERT_EQ(edges.size(), copy.size());
    for (size_t i = 0; i < edges.size(); ++i) {
      EXPECT_EQ(edges[i].other, copy[i].other);
    }
    EXPECT_EQ(associator.stats().observations, before.observations);
  };
  Edge nan = RangeBearingEdge(1, std::nan(""), 0.0, 12);
  expect_error({RangeBearingEdge(1, 4.0, 0.0), nan}, 1,
               "edge 1 (line 12): measurement is not finite");
  Edge not_spd = RangeBearingEdge(1, 4.0, 0.0, 13);
  not_spd.information(1, 1) = -1.0;
  expect_error({not_spd}, 1, "edge 0 (line 13): information is not positive");
  Edge inf_info = RangeBearingEdge(1, 4.0, 0.0);
  inf_info.information(0, 0) = INFINITY;
  expect_error({inf_info}, 1, "NaN or Inf");
  expect_error({RangeBearingEdge(0, 4.0, 0.0)}, 1,
               "observed from pose 0, expected 1");
  Edge odometry;
  odometry.kind = EdgeKind::kRelativePose;
  odometry.pose = 1;
  expect_error({odometry}, 1, "not a point, range-bearing or line");
  expect_error({RangeBearingEdge(5, 4.0, 0.0)}, 5, "pose 5 is not in the");
  SmootherAssociationOptions bad;
  bad.candidate_radius_m = std::nan("");
  SmootherAssociator bad_associator(bad, 0);
  std::vector<Edge> edges = {RangeBearingEdge(1, 4.0, 0.0)};
  EXPECT_FALSE(bad_associator.Associate(1, &smoother_, &edges).ok());
  EXPECT_EQ(edges[0].other, -1);
}

// A whole simulated run of the points world: with nearest-neighbour
// association the smoothers find the simulator's landmarks (one map landmark
// per true one, never two true ones merged), and their online estimates are
// the known-association estimates.
TEST(SmootherAssociation, NearestNeighbourFindsTheSimulatedLandmarks) {
  PointWorldOptions world;
  world.steps = 400;
  PointWorldRun sim;
  ASSERT_TRUE(SimulatePointWorld(world, 21, &sim).ok());
  const auto controls = ControlsPerPose(sim.measured_controls, sim.pose_steps);
  ComparisonOptions options;
  options.run_ekf = false;
  options.pose_covariances = false;
  std::vector<EstimatorTrace> known, nn;
  ASSERT_TRUE(RunComparison(sim.graph, &controls, options, &known).ok());
  options.smoother_nn_association = true;
  const Status s = RunComparison(sim.graph, &controls, options, &nn);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(nn.size(), 2u);
  int observations = 0;
  std::set<LandmarkId> seen;
  for (const Edge& e : sim.graph.edges) {
    if (!IsLandmarkEdge(e.kind)) continue;
    ++observations;
    seen.insert(e.other);
  }
  for (size_t t = 0; t < nn.size(); ++t) {
    const SmootherAssociationStats& a = nn[t].association;
    SCOPED_TRACE(nn[t].name);
    EXPECT_EQ(a.observations, observations);
    EXPECT_EQ(a.dropped, 0);
    // One new landmark per true landmark (the marginalised smoother keeps
    // every landmark with the default lag:50, so none starts afresh).
    EXPECT_EQ(a.created, static_cast<int>(seen.size()));
    EXPECT_EQ(a.associated, observations - a.created);
    // The map: each estimated landmark sits on one true one.
    std::map<LandmarkId, LandmarkId> true_of;  // map id -> nearest true id
    for (const auto& [id, l] : nn[t].final_estimate.landmarks) {
      double best = INFINITY;
      for (const LandmarkVertex& v : sim.graph.landmarks) {
        const double d = (sim.true_landmarks.at(v.id) - l).norm();
        if (d < best) {
          best = d;
          true_of[id] = v.id;
        }
      }
      EXPECT_LT(best, 0.5) << "landmark " << id;
    }
    std::set<LandmarkId> distinct;
    for (const auto& [id, truth] : true_of) distinct.insert(truth);
    EXPECT_EQ(distinct.size(), true_of.size());
    ASSERT_EQ(nn[t].pose.size(), known[t].pose.size());
    double worst = 0;
    for (size_t k = 0; k < nn[t].pose.size(); ++k) {
      worst = std::max(worst, (nn[t].pose[k] - known[t].pose[k]).norm());
    }
    // Same factors, added in the same order: the same estimates up to the
    // extra composition Update() the association step does.
    EXPECT_LT(worst, 1e-6);
  }
}

}  // namespace
}  // namespace splam
