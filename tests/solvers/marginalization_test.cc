#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "solvers/graph_runner.h"
#include "solvers/smoother.h"
#include "tests/solvers/simulated_graph.h"

namespace splam {
namespace {

using testing_sim::Simulate;
using testing_sim::Simulated;

// Poses first, first + 1, ..., end - 1.
std::vector<PoseId> PoseRange(PoseId first, PoseId end) {
  std::vector<PoseId> ids;
  for (PoseId id = first; id < end; ++id) ids.push_back(id);
  return ids;
}

Eigen::MatrixXd Covariance(Smoother* s, const std::vector<PoseId>& poses,
                           const std::vector<LandmarkId>& landmarks) {
  Eigen::MatrixXd cov;
  Status st = s->MarginalCovariance(poses, landmarks, &cov);
  EXPECT_TRUE(st.ok()) << st.message();
  return cov;
}

// After a re-solve, the kept poses and landmarks are where they were and the
// joint covariance of {cov_poses, landmarks} is unchanged.
void ExpectKeptUnchanged(Smoother* s, const Estimate& before,
                         const std::vector<PoseId>& poses,
                         const std::vector<LandmarkId>& landmarks,
                         const std::vector<PoseId>& cov_poses,
                         const Eigen::MatrixXd& cov_before) {
  for (PoseId id : poses) {
    EXPECT_LT((s->Pose(id) - before.poses.at(id)).norm(), 1e-6) << id;
  }
  for (LandmarkId id : landmarks) {
    EXPECT_LT((s->Landmark(id) - before.landmarks.at(id)).norm(), 1e-6) << id;
  }
  const Eigen::MatrixXd cov_after = Covariance(s, cov_poses, landmarks);
  ASSERT_EQ(cov_after.rows(), cov_before.rows());
  EXPECT_LT((cov_after - cov_before).norm(), 1e-6 * cov_before.norm());
}

// At the linearisation point the Schur complement is exact: marginalising
// poses of a solved problem and re-solving leaves the estimate and the
// marginal covariance of every kept variable unchanged (to solver precision).
TEST(MarginalizationTest, ExactAtTheLinearisationPoint) {
  Simulated sim = Simulate(120, 2, 10, 21);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  const std::vector<PoseId> kept_poses = {60, 90, 119};
  std::vector<LandmarkId> kept_landmarks;
  for (const LandmarkVertex& l : sim.graph.landmarks) {
    const bool observed = std::any_of(
        sim.graph.edges.begin(), sim.graph.edges.end(), [&](const Edge& e) {
          return IsLandmarkEdge(e.kind) && e.other == l.id;
        });
    if (observed) kept_landmarks.push_back(l.id);
  }
  ASSERT_GE(kept_landmarks.size(), 5u);
  const Estimate before = s.GetEstimate();
  const Eigen::MatrixXd cov_before = Covariance(&s, kept_poses, kept_landmarks);
  ASSERT_EQ(cov_before.rows(), 9 + 2 * static_cast<int>(kept_landmarks.size()));
  const double cost_before = s.Cost();

  std::vector<PoseId> remove;
  for (PoseId id = 1; id < 50; ++id) remove.push_back(id);
  ASSERT_TRUE(s.Marginalize(remove).ok());
  EXPECT_EQ(s.num_active_poses(), 120 - 49);
  const SolveSummary again = s.Solve();
  EXPECT_TRUE(again.usable);
  for (PoseId id = 50; id < 120; ++id) {
    EXPECT_LT((s.Pose(id) - before.poses.at(id)).norm(), 1e-6) << id;
  }
  for (LandmarkId id : kept_landmarks) {
    EXPECT_LT((s.Landmark(id) - before.landmarks.at(id)).norm(), 1e-6) << id;
  }
  const Eigen::MatrixXd cov_after = Covariance(&s, kept_poses, kept_landmarks);
  ASSERT_EQ(cov_after.rows(), cov_before.rows());
  EXPECT_LT((cov_after - cov_before).norm(), 1e-6 * cov_before.norm())
      << "before\n"
      << cov_before.topLeftCorner(3, 3) << "\nafter\n"
      << cov_after.topLeftCorner(3, 3);
  // The prior keeps the marginalised part's cost structure: the minimum of
  // the reduced problem differs from the full one only by the constant
  // (already-achieved) cost of the removed factors, so it can only be lower.
  EXPECT_LE(s.Cost(), cost_before + 1e-6);
}

// Nonlinear case: marginalise old poses while data keeps arriving, then
// compare with full smoothing of everything. The linearisation points are
// then fixed before the end, so agreement is within a fraction of sigma,
// not exact.
// Landmark SLAM without pose-to-pose loop closures: every measurement reaches
// a landmark or a recent pose, so a fixed lag loses no information, only
// linearisation accuracy.
TEST(MarginalizationTest, FixedLagStaysCloseToFullSmoothing) {
  Simulated sim = Simulate(200, 0, 15, 5);
  Smoother full;
  RunSummary run;
  ASSERT_TRUE(RunIncremental(sim.graph, RunOptions(), &full, &run).ok());
  const Eigen::MatrixXd cov_full = Covariance(&full, {199}, {});

  RunOptions lag;
  lag.marginalization.policy = MarginalizationPolicy::kFixedLag;
  lag.marginalization.lag = 40;
  Smoother marg;
  RunSummary r2;
  ASSERT_TRUE(RunIncremental(sim.graph, lag, &marg, &r2).ok());
  EXPECT_LE(marg.num_active_poses(), 41 + 1);  // lag + the gauge anchor
  EXPECT_GT(r2.marginalised_poses, 100);
  EXPECT_EQ(r2.dropped_edges, 0);
  Eigen::Vector3d d = marg.Pose(199) - full.Pose(199);
  d(2) = WrapAngle(d(2));
  const double mahalanobis = std::sqrt(d.dot(cov_full.inverse() * d));
  EXPECT_LT(mahalanobis, 0.5) << d.transpose();
  const Eigen::MatrixXd cov_marg = Covariance(&marg, {199}, {});
  // Same uncertainty to within 20 % in every direction.
  const Eigen::Matrix3d ratio = cov_full.inverse() * cov_marg;
  Eigen::Vector3cd eig = ratio.eigenvalues();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(eig(i).real(), 1.0, 0.2) << eig.transpose();
  }
}

// Poses in the middle of a chain: their Markov blanket (the two neighbours)
// gets only relative information, a rank-deficient Schur complement (the
// gauge null space), which must be kept as its informative directions only;
// a second removal then folds that prior into the next one.
TEST(MarginalizationTest, RelativeOnlyBlanketIsExact) {
  Simulated sim = Simulate(80, 0, 0, 3);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  const std::vector<PoseId> kept = {10, 50, 79};
  const Eigen::MatrixXd cov_before = Covariance(&s, kept, {});
  const Estimate before = s.GetEstimate();
  ASSERT_TRUE(s.Marginalize(PoseRange(20, 40)).ok());
  ASSERT_TRUE(s.Marginalize({40, 41}).ok());  // reaches the first prior
  ASSERT_TRUE(s.Solve().usable);
  ExpectKeptUnchanged(&s, before, {0, 10, 19, 42, 50, 79}, {}, kept,
                      cov_before);
}

// Landmarks seen only by the poses being removed go with them (policy
// kMarginaliseUnseen); the others stay. At the linearisation point the
// Schur complement is still exact for everything kept.
TEST(MarginalizationTest, UnseenLandmarksGoWithThePosesExactly) {
  Simulated sim = Simulate(120, 2, 10, 21);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  const std::vector<PoseId> remove = PoseRange(1, 50);
  // Which landmarks only poses < 50 observe, from the graph itself.
  std::set<LandmarkId> seen_early, seen_late;
  for (const Edge& e : sim.graph.edges) {
    if (!IsLandmarkEdge(e.kind)) continue;
    (e.pose < 50 ? seen_early : seen_late).insert(e.other);
  }
  std::vector<LandmarkId> expect_removed,
      kept_landmarks(seen_late.begin(), seen_late.end());
  for (LandmarkId id : seen_early) {
    if (seen_late.count(id) == 0) expect_removed.push_back(id);
  }
  ASSERT_GE(expect_removed.size(), 1u) << "the test world must have one";
  ASSERT_GE(kept_landmarks.size(), 3u);
  const std::vector<PoseId> kept_poses = {60, 90, 119};
  const Estimate before = s.GetEstimate();
  const Eigen::MatrixXd cov_before = Covariance(&s, kept_poses, kept_landmarks);

  ASSERT_TRUE(
      s.Marginalize(remove, LandmarkMarginalization::kMarginaliseUnseen).ok());
  EXPECT_EQ(s.num_marginalised_landmarks(),
            static_cast<int>(expect_removed.size()));
  for (LandmarkId id : expect_removed) {
    EXPECT_TRUE(s.IsLandmarkMarginalised(id)) << id;
    // Still readable: the estimate at removal.
    EXPECT_EQ(s.Landmark(id), before.landmarks.at(id));
  }
  for (LandmarkId id : kept_landmarks)
    EXPECT_FALSE(s.IsLandmarkMarginalised(id)) << id;
  ASSERT_TRUE(s.Solve().usable);
  ExpectKeptUnchanged(&s, before, PoseRange(50, 120), kept_landmarks,
                      kept_poses, cov_before);
}

// A marginalised landmark: no new factor reaches it and no covariance is
// given for it, until AddLandmark starts it afresh (same kind only).
TEST(MarginalizationTest, MarginalisedLandmarkIsRefusedUntilRestarted) {
  Simulated sim = Simulate(120, 2, 10, 21);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  ASSERT_TRUE(s.Marginalize(PoseRange(1, 110),
                            LandmarkMarginalization::kMarginaliseUnseen)
                  .ok());
  LandmarkId gone = -1;
  for (const LandmarkVertex& l : sim.graph.landmarks) {
    if (s.IsLandmarkMarginalised(l.id)) gone = l.id;
  }
  ASSERT_GE(gone, 0) << "no landmark was marginalised";
  const Eigen::Matrix2d info = Eigen::Matrix2d::Identity() * 100.0;
  Status st = s.AddPointObservation(119, gone, Eigen::Vector2d(1, 0), info);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("landmark " + std::to_string(gone)),
            std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("marginalised"), std::string::npos)
      << st.message();
  Eigen::MatrixXd cov;
  st = s.MarginalCovariance({119}, {gone}, &cov);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("marginalised"), std::string::npos)
      << st.message();
  st = s.AddLandmark(gone, LandmarkKind::kLine);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("another kind"), std::string::npos)
      << st.message();
  EXPECT_TRUE(s.IsLandmarkMarginalised(gone));

  const int marginalised = s.num_marginalised_landmarks();
  ASSERT_TRUE(s.AddLandmark(gone, LandmarkKind::kPoint).ok());
  EXPECT_FALSE(s.IsLandmarkMarginalised(gone));
  EXPECT_EQ(s.num_restarted_landmarks(), 1);
  EXPECT_EQ(s.num_marginalised_landmarks(), marginalised - 1);
  ASSERT_TRUE(
      s.AddPointObservation(119, gone, Eigen::Vector2d(1, 0), info).ok());
  ASSERT_TRUE(
      s.AddPointObservation(118, gone, Eigen::Vector2d(1.5, 0.2), info).ok());
  ASSERT_TRUE(s.Solve().usable);
  // Fresh: initialised from the new observations, not the old value.
  const Eigen::Vector2d expected =
      TransformPoint<double>(s.Pose(119), Eigen::Vector2d(1, 0));
  EXPECT_LT((s.Landmark(gone) - expected).norm(), 0.6);
  EXPECT_TRUE(s.MarginalCovariance({119}, {gone}, &cov).ok());
  // A live landmark is still a duplicate.
  EXPECT_FALSE(s.AddLandmark(gone, LandmarkKind::kPoint).ok());
}

// With "+landmarks" a fixed lag bounds the whole state, not only the poses:
// what stays is what the kept poses see (and the prior over them).
TEST(MarginalizationTest, FixedLagWithLandmarksBoundsTheState) {
  Simulated sim = Simulate(400, 0, 60, 8);
  RunOptions lag;
  ASSERT_TRUE(
      ParseMarginalizationPolicy("lag:20+landmarks", &lag.marginalization)
          .ok());
  EXPECT_TRUE(lag.marginalization.landmarks);
  lag.final_full_solve = false;
  Smoother s;
  RunSummary r;
  ASSERT_TRUE(RunIncremental(sim.graph, lag, &s, &r).ok());
  EXPECT_GT(r.marginalised_landmarks, 0);
  EXPECT_GT(r.restarted_landmarks, 0) << "the walk revisits its landmarks";
  std::set<LandmarkId> seen_by_active;
  const std::vector<PoseId> active = s.ActivePoses();
  const std::set<PoseId> active_set(active.begin(), active.end());
  for (const Edge& e : sim.graph.edges) {
    if (IsLandmarkEdge(e.kind) && active_set.count(e.pose))
      seen_by_active.insert(e.other);
  }
  for (const LandmarkVertex& l : sim.graph.landmarks) {
    if (!s.HasLandmark(l.id)) continue;
    if (seen_by_active.count(l.id) == 0) {
      EXPECT_TRUE(s.IsLandmarkMarginalised(l.id)) << l.id;
    }
  }
  // Consistent with full smoothing of everything to within its uncertainty
  // (less information, never overconfident by much).
  Smoother full;
  RunSummary rf;
  ASSERT_TRUE(RunIncremental(sim.graph, RunOptions(), &full, &rf).ok());
  const Eigen::MatrixXd cov_full = Covariance(&full, {399}, {});
  const Eigen::MatrixXd cov_lag = Covariance(&s, {399}, {});
  EXPECT_GE(cov_lag.trace(), 0.95 * cov_full.trace());
  Eigen::Vector3d d = s.Pose(399) - sim.truth[399];
  d(2) = WrapAngle(d(2));
  EXPECT_LT(std::sqrt(d.dot(cov_lag.inverse() * d)),
            std::sqrt(16.27))  // chi2(3) 99.9 %
      << d.transpose();

  MarginalizationOptions bad;
  EXPECT_FALSE(ParseMarginalizationPolicy("full+landmarks", &bad).ok());
  EXPECT_FALSE(ParseMarginalizationPolicy("+landmarks", &bad).ok());
  EXPECT_FALSE(ParseMarginalizationPolicy("lag:+landmarks", &bad).ok());
}

// A loop closure to a pose that was already marginalised cannot be used: the
// runner drops it and counts it; the smoother refuses it with an error.
TEST(MarginalizationTest, EdgesToMarginalisedPosesAreDroppedAndCounted) {
  Simulated sim = Simulate(200, 2, 0, 5);
  RunOptions lag;
  lag.marginalization.policy = MarginalizationPolicy::kFixedLag;
  lag.marginalization.lag = 20;
  Smoother marg;
  RunSummary r;
  ASSERT_TRUE(RunIncremental(sim.graph, lag, &marg, &r).ok());
  EXPECT_GT(r.dropped_edges, 0);
  Status st = marg.AddRelativePose(3, 199, Eigen::Vector3d(1, 0, 0),
                                   Eigen::Matrix3d::Identity());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("marginalised"), std::string::npos)
      << st.message();
}

TEST(MarginalizationTest, BadRequestsAreClearErrorsAndChangeNothing) {
  Simulated sim = Simulate(30, 1, 3, 9);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  const double cost = s.Cost();
  const int factors = s.num_factors();
  Status st = s.Marginalize({1, 2, 777});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("unknown pose 777"), std::string::npos)
      << st.message();
  st = s.Marginalize({0});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("gauge anchor"), std::string::npos)
      << st.message();
  std::vector<PoseId> all;
  for (PoseId id = 1; id < 30; ++id) all.push_back(id);
  all.push_back(0);
  st = s.Marginalize(all);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(s.num_factors(), factors);
  EXPECT_DOUBLE_EQ(s.Cost(), cost);
  // Pending measurements: solve first.
  ASSERT_TRUE(s.AddRelativePose(3, 20, Eigen::Vector3d(1, 0, 0),
                                Eigen::Matrix3d::Identity())
                  .ok());
  st = s.Marginalize({1});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("Update()"), std::string::npos) << st.message();
  s.Update();
  ASSERT_TRUE(s.Marginalize({1, 2}).ok());
  st = s.Marginalize({2});
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("already marginalised"), std::string::npos);
  Eigen::MatrixXd cov;
  EXPECT_FALSE(s.MarginalCovariance({1}, {}, &cov).ok());
}

TEST(MarginalizationTest, RemovedPosesStayReadableAsHistory) {
  Simulated sim = Simulate(40, 0, 6, 13);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  const Eigen::Vector3d at_removal = s.Pose(5);
  int observations_of_5 = 0;
  for (const Edge& e : sim.graph.edges) {
    observations_of_5 += e.kind == EdgeKind::kPoint && e.pose == 5;
  }
  ASSERT_TRUE(s.Marginalize({3, 4, 5}).ok());
  s.Solve();
  EXPECT_TRUE(s.IsMarginalised(5));
  EXPECT_TRUE(s.Pose(5).isApprox(at_removal));
  PoseHistory h;
  ASSERT_TRUE(s.History(5, &h));
  EXPECT_TRUE(h.T_w_at_removal.isApprox(at_removal));
  EXPECT_EQ(static_cast<int>(h.observed_landmarks.size()), observations_of_5);
  EXPECT_FALSE(s.History(6, &h));
  const std::vector<PoseId> active = s.ActivePoses();
  EXPECT_EQ(active.size(), 37u);
  EXPECT_EQ(std::count(active.begin(), active.end(), 5), 0);
}

}  // namespace
}  // namespace splam

namespace splam {
namespace {

// The three covariance back-ends (different algorithms: CHOLMOD column
// solves, sparse QR, dense SVD) agree on a small problem with landmarks and
// a marginalisation prior. (SmootherTest.MarginalCovarianceOfOneEdge checks
// the default back-end against a closed form.)
TEST(CovarianceBackendTest, BackendsAgree) {
  testing_sim::Simulated sim = testing_sim::Simulate(40, 1, 4, 17);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  ASSERT_TRUE(s.Marginalize({1, 2, 3}).ok());
  s.Solve();
  std::vector<LandmarkId> observed;
  for (const Edge& e : sim.graph.edges) {
    if (IsLandmarkEdge(e.kind) && std::find(observed.begin(), observed.end(),
                                            e.other) == observed.end()) {
      observed.push_back(e.other);
    }
  }
  ASSERT_FALSE(observed.empty());
  const std::vector<PoseId> poses = {10, 39};
  Eigen::MatrixXd cholmod, qr, svd;
  ASSERT_TRUE(s.MarginalCovariance(poses, observed, &cholmod,
                                   CovarianceBackend::kCholmodColumns)
                  .ok());
  ASSERT_TRUE(s.MarginalCovariance(poses, observed, &qr,
                                   CovarianceBackend::kCeresSparseQr)
                  .ok());
  ASSERT_TRUE(s.MarginalCovariance(poses, observed, &svd,
                                   CovarianceBackend::kCeresDenseSvd)
                  .ok());
  EXPECT_LT((cholmod - qr).norm(), 1e-8 * qr.norm());
  EXPECT_LT((cholmod - svd).norm(), 1e-8 * svd.norm());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cholmod);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

// With robust losses in their robust region, the CHOLMOD back-end's
// blockwise information matrix (sqrt(rho') weights) matches
// ceres::Problem::Evaluate's corrected Jacobian that SPARSE_QR uses. The
// covariance is taken at a perturbed initial guess, not solved: at an
// optimum with small robust scales most residuals are exactly zero (L1-like)
// and the losses would be inactive.
TEST(CovarianceBackendTest, RobustLossesAgreeWithCeresEvaluate) {
  testing_sim::Simulated sim = testing_sim::Simulate(40, 1, 4, 23);
  for (size_t i = 1; i < sim.graph.poses.size(); ++i) {
    PoseVertex& p = sim.graph.poses[i];
    p.has_initial = true;
    p.initial = sim.truth[i] + Eigen::Vector3d(0.3 * std::sin(1.7 * i),
                                               0.3 * std::cos(2.3 * i),
                                               0.1 * std::sin(0.9 * i));
  }
  SmootherOptions options;
  ASSERT_TRUE(ParseFamilyLosses("odom=huber:1,loop=dcs:1", &options).ok());
  Smoother s(options);
  int components = 0;
  ASSERT_TRUE(LoadGraph(sim.graph, &s, &components).ok());
  int down_weighted = 0;
  for (FactorFamily family : {FactorFamily::kOdometry, FactorFamily::kLoop}) {
    for (const FactorWeight& w : s.RelativePoseWeights(family)) {
      if (w.weight < 0.9) ++down_weighted;
    }
  }
  ASSERT_GT(down_weighted, 10) << "the losses must be active for this test";
  // (Landmark factors are added at the first solve, so only poses here.)
  Eigen::MatrixXd cholmod, qr;
  Status st = s.MarginalCovariance({5, 20, 39}, {}, &cholmod,
                                   CovarianceBackend::kCholmodColumns);
  ASSERT_TRUE(st.ok()) << st.message();
  st = s.MarginalCovariance({5, 20, 39}, {}, &qr,
                            CovarianceBackend::kCeresSparseQr);
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_LT((cholmod - qr).norm(), 1e-8 * qr.norm());
}

TEST(CovarianceBackendTest, RankDeficiencyIsAnErrorInEveryBackend) {
  for (CovarianceBackend b :
       {CovarianceBackend::kCholmodColumns, CovarianceBackend::kCeresSparseQr,
        CovarianceBackend::kCeresDenseSvd}) {
    Smoother s;
    ASSERT_TRUE(s.AddPose(0, Eigen::Vector3d::Zero()).ok());
    ASSERT_TRUE(s.AddLandmark(5, LandmarkKind::kPoint).ok());
    ASSERT_TRUE(s.AddBearing(0, 5, 0.3, 100.0).ok());  // depth unobservable
    s.Solve();
    Eigen::MatrixXd cov;
    Status st = s.MarginalCovariance({}, {5}, &cov, b);
    EXPECT_FALSE(st.ok()) << static_cast<int>(b);
  }
}

}  // namespace
}  // namespace splam
