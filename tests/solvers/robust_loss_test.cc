// Robust losses in the smoother: per-family losses from a spec, the reported
// cost is the robust cost, and dynamic covariance scaling rejects false loop
// closures that least squares follows.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <utility>

#include "datasets/outliers.h"
#include "factors/random.h"
#include "factors/se2.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace {

// Two laps of a circle (radius 5 m, 40 poses a lap) with noisy odometry and a
// loop closure from every pose of the second lap to the same place on the
// first. Initial values are composed odometry (drifted).
Graph TwoLaps(uint32_t seed) {
  Rng rng(seed, 7);
  const int per_lap = 40;
  const double step = 2 * kPi / per_lap;
  const double chord = 2 * 5.0 * std::sin(step / 2);
  const Eigen::Vector3d T_ab(chord, 0.0, step);
  const double sigma_t = 0.02;
  const double sigma_r = 0.005;
  Eigen::Matrix3d info =
      Eigen::Vector3d(1 / (sigma_t * sigma_t), 1 / (sigma_t * sigma_t),
                      1 / (sigma_r * sigma_r))
          .asDiagonal();
  auto noisy = [&](const Eigen::Vector3d& t) {
    return Eigen::Vector3d(t(0) + sigma_t * rng.Gaussian(),
                           t(1) + sigma_t * rng.Gaussian(),
                           WrapAngle(t(2) + sigma_r * rng.Gaussian()));
  };
  Graph g;
  g.source = "two_laps";
  Eigen::Vector3d guess = Eigen::Vector3d::Zero();
  for (int i = 0; i < 2 * per_lap; ++i) {
    PoseVertex p;
    p.id = i;
    p.has_initial = true;
    p.initial = guess;
    g.poses.push_back(p);
    if (i + 1 < 2 * per_lap) {
      Edge e;
      e.pose = i;
      e.other = i + 1;
      e.measurement = noisy(T_ab);
      e.information = info;
      g.edges.push_back(e);
      guess = Compose<double>(guess, e.measurement);
    }
  }
  for (int i = per_lap; i < 2 * per_lap; ++i) {
    Edge e;
    e.pose = i - per_lap;
    e.other = i;
    e.measurement = noisy(Eigen::Vector3d::Zero());
    e.information = info;
    g.edges.push_back(e);
  }
  return g;
}

double PositionRmse(const Estimate& a, const Estimate& b) {
  double sum = 0;
  for (const auto& [id, pose] : a.poses) {
    sum += (pose.head<2>() - b.poses.at(id).head<2>()).squaredNorm();
  }
  return std::sqrt(sum / a.poses.size());
}

TEST(RobustLossSmootherTest, ParsesFamilyLossesAndRejectsBadItems) {
  SmootherOptions o;
  ASSERT_TRUE(ParseFamilyLosses("loop=dcs:2,odom=huber:3", &o).ok());
  EXPECT_EQ(o.losses[static_cast<int>(FactorFamily::kLoop)].kind,
            LossKind::kDcs);
  EXPECT_EQ(o.losses[static_cast<int>(FactorFamily::kOdometry)].kind,
            LossKind::kHuber);
  EXPECT_DOUBLE_EQ(o.losses[static_cast<int>(FactorFamily::kOdometry)].scale,
                   3.0);
  EXPECT_EQ(o.losses[static_cast<int>(FactorFamily::kLandmark)].kind,
            LossKind::kNone);
  for (const char* bad : {"loop", "wheel=huber", "loop=tukey", "loop=huber,",
                          "", "loop=huber,loop=cauchy"}) {
    SmootherOptions before = o;
    const Status s = ParseFamilyLosses(bad, &o);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_FALSE(s.message().empty());
    EXPECT_EQ(o.losses[static_cast<int>(FactorFamily::kLoop)].kind,
              before.losses[static_cast<int>(FactorFamily::kLoop)].kind);
  }
}

TEST(RobustLossSmootherTest, ReportedCostIsTheRobustCost) {
  Graph g = TwoLaps(3);
  g.edges.back().measurement =
      Eigen::Vector3d(3.0, -2.0, 1.0);  // one bad closure
  RunOptions plain;
  RunOptions robust;
  ASSERT_TRUE(ParseFamilyLosses("loop=cauchy:1", &robust.smoother).ok());
  Smoother a(plain.smoother);
  Smoother b(robust.smoother);
  int components = 0;
  ASSERT_TRUE(LoadGraph(g, &a, &components).ok());
  ASSERT_TRUE(LoadGraph(g, &b, &components).ok());
  // Same values, so the costs differ only by rho on the loop closures.
  double expected = 0.0;
  for (const FactorWeight& w : a.RelativePoseWeights(FactorFamily::kOdometry)) {
    expected += 0.5 * w.chi2;
  }
  for (const FactorWeight& w : a.RelativePoseWeights(FactorFamily::kLoop)) {
    expected += 0.5 * std::log1p(w.chi2);  // Cauchy, a = 1
  }
  EXPECT_NEAR(b.Cost(), expected, 1e-9 * expected);
  EXPECT_LT(b.Cost(), 0.5 * a.Cost());
  RunSummary run;
  Smoother c(robust.smoother);
  ASSERT_TRUE(RunBatch(g, robust, &c, &run).ok());
  EXPECT_NEAR(run.final_cost, c.Cost(), 1e-9 * run.final_cost);
}

TEST(RobustLossSmootherTest,
     DcsRejectsFalseLoopClosuresThatLeastSquaresFollows) {
  const Graph clean = TwoLaps(11);
  RunOptions plain;
  Smoother reference(plain.smoother);
  RunSummary run;
  ASSERT_TRUE(RunBatch(clean, plain, &reference, &run).ok());
  const Estimate optimum = reference.GetEstimate();

  Graph corrupted = clean;
  FalseLoopClosureOptions fo;
  fo.fraction_of_loop_closures = 0.1;  // 4 false closures among 40 true ones
  fo.seed = 5;
  std::vector<size_t> added;
  ASSERT_TRUE(AddFalseLoopClosures(fo, &corrupted, &added).ok());
  ASSERT_EQ(added.size(), 4u);
  std::set<std::pair<PoseId, PoseId>> false_pairs;
  for (size_t i : added)
    false_pairs.insert({corrupted.edges[i].pose, corrupted.edges[i].other});

  Smoother ls(plain.smoother);
  ASSERT_TRUE(RunBatch(corrupted, plain, &ls, &run).ok());
  const double ls_error = PositionRmse(ls.GetEstimate(), optimum);
  EXPECT_GT(ls_error, 0.5) << "least squares should follow the false closures";

  RunOptions dcs;
  ASSERT_TRUE(ParseFamilyLosses("loop=dcs:11.34", &dcs.smoother).ok());
  Smoother robust(dcs.smoother);
  ASSERT_TRUE(RunBatch(corrupted, dcs, &robust, &run).ok());
  EXPECT_TRUE(run.converged) << run.message;
  EXPECT_LT(PositionRmse(robust.GetEstimate(), optimum), 0.01);
  int rejected_false = 0;
  for (const FactorWeight& w :
       robust.RelativePoseWeights(FactorFamily::kLoop)) {
    if (false_pairs.count({w.a, w.b}) != 0) {
      rejected_false += w.weight < 0.1 ? 1 : 0;
    } else {
      EXPECT_GT(w.weight, 0.5) << "true closure " << w.a << " -> " << w.b;
    }
  }
  EXPECT_EQ(rejected_false, 4);

  // The incremental runner uses the same losses in its window solves.
  Smoother incremental(dcs.smoother);
  ASSERT_TRUE(RunIncremental(corrupted, dcs, &incremental, &run).ok());
  EXPECT_LT(PositionRmse(incremental.GetEstimate(), optimum), 0.01);
}

// Marginalisation linearises robust factors with their IRLS weight and keeps
// the resulting prior Gaussian (never robust). On data without outliers,
// losses whose knee lies beyond every residual give weight 1 everywhere, so a
// fixed-lag run with them must match the least-squares fixed-lag run.
// Four poses observe one point; the last observation is 2 m off. With DCS on
// the landmark family that observation's weight falls near 0 and the others
// stay near 1; with least squares every weight is 1.
TEST(RobustLossSmootherTest, LandmarkWeightsShowTheRejectedObservation) {
  for (const bool robust : {false, true}) {
    SmootherOptions o;
    if (robust) {
      ASSERT_TRUE(ParseFamilyLosses("landmark=dcs:1", &o).ok());
    }
    Smoother s(o);
    const Eigen::Vector2d point(2.0, 1.0);
    const Eigen::Matrix3d odometry_information =
        Eigen::Vector3d(1e4, 1e4, 1e4).asDiagonal();
    const Eigen::Matrix2d observation_information =
        Eigen::Vector2d(100.0, 100.0).asDiagonal();
    ASSERT_TRUE(s.AddLandmark(100, LandmarkKind::kPoint).ok());
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d pose(0.5 * i, 0.0, 0.0);
      ASSERT_TRUE(s.AddPose(i, pose).ok());
      if (i > 0) {
        ASSERT_TRUE(s.AddRelativePose(i - 1, i, Eigen::Vector3d(0.5, 0, 0),
                                      odometry_information)
                        .ok());
      }
      Eigen::Vector2d p_a = point - pose.head<2>();
      if (i == 3) p_a += Eigen::Vector2d(2.0, 0.0);  // the outlier
      ASSERT_TRUE(
          s.AddPointObservation(i, 100, p_a, observation_information).ok());
      s.Update();
    }
    s.Solve();
    const std::vector<FactorWeight> w = s.LandmarkWeights();
    ASSERT_EQ(w.size(), 4u);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(w[i].a, i);
      EXPECT_EQ(w[i].b, 100);
      EXPECT_EQ(w[i].family, FactorFamily::kLandmark);
      if (!robust) {
        EXPECT_EQ(w[i].weight, 1.0);
      } else if (i < 3) {
        EXPECT_GT(w[i].weight, 0.9) << i << " chi2 " << w[i].chi2;
      } else {
        EXPECT_LT(w[i].weight, 0.01) << "chi2 " << w[i].chi2;
        EXPECT_GT(w[i].chi2, 100.0);
      }
    }
    // No relative-pose factor is a landmark weight, and vice versa.
    EXPECT_EQ(s.RelativePoseWeights(FactorFamily::kOdometry).size(), 3u);
  }
}

TEST(RobustLossSmootherTest, RobustLossesWorkWithMarginalisation) {
  Graph g = TwoLaps(2);
  RunOptions robust;
  ASSERT_TRUE(
      ParseFamilyLosses("odom=huber:10,loop=dcs:30", &robust.smoother).ok());
  robust.marginalization.policy = MarginalizationPolicy::kFixedLag;
  // Lag 50 > the 40 poses a loop closure spans: every closure is kept, and
  // the 30 poses marginalised carry robust odometry and loop factors.
  robust.marginalization.lag = 50;
  RunOptions plain;
  plain.marginalization = robust.marginalization;
  Smoother a(robust.smoother);
  Smoother b(plain.smoother);
  RunSummary ra, rb;
  ASSERT_TRUE(RunIncremental(g, robust, &a, &ra).ok());
  ASSERT_TRUE(RunIncremental(g, plain, &b, &rb).ok());
  EXPECT_GT(ra.marginalised_poses, 0);
  EXPECT_EQ(ra.marginalised_poses, rb.marginalised_poses);
  EXPECT_EQ(ra.dropped_edges, 0);
  EXPECT_EQ(a.RelativePoseWeights(FactorFamily::kLoop).size(),
            b.RelativePoseWeights(FactorFamily::kLoop).size());
  for (const FactorWeight& w : a.RelativePoseWeights(FactorFamily::kLoop)) {
    EXPECT_DOUBLE_EQ(w.weight, 1.0)
        << w.a << " -> " << w.b << " chi2 " << w.chi2;
  }
  // Not bit-identical: Ceres takes its robust-loss code path, and the window
  // solves stop at a relative cost change of 1e-6.
  EXPECT_LT(PositionRmse(a.GetEstimate(), b.GetEstimate()), 1e-3);
  EXPECT_NEAR(ra.final_cost, rb.final_cost, 1e-6 * rb.final_cost);
}

}  // namespace
}  // namespace splam
