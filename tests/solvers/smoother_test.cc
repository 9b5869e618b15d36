#include "solvers/smoother.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <random>

#include "factors/line_factor.h"
#include "factors/se2.h"
#include "solvers/graph_runner.h"
#include "tests/solvers/simulated_graph.h"

namespace splam {
namespace {

using testing_sim::Simulate;
using testing_sim::Simulated;

TEST(SmootherTest, OptionsValidation) {
  SmootherOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.window_poses = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("window_poses"), std::string::npos);
  o = SmootherOptions();
  o.full_solve_chi2_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&error));
  o = SmootherOptions();
  o.drift_tolerance = -1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("drift_tolerance"), std::string::npos);
}

// The drift budget: with none (0) the accepted windows are never followed by
// a full solve; with a tiny budget every window that passed with a boundary
// decrease above it becomes a full solve, flagged as such (windows with no
// force on their boundary stay windows): in the same step, or, with
// defer_drift_solve, in the next step that is not pure odometry.
TEST(SmootherTest, DriftBudgetTurnsPassedWindowsIntoFullSolves) {
  const Simulated sim = Simulate(120, 3, 12, 5);
  for (bool defer : {false, true}) {
    SCOPED_TRACE(defer ? "deferred" : "same step");
    int windows_without_budget = 0;
    for (double budget : {0.0, 1e-12}) {
      SmootherOptions o;
      o.drift_tolerance = budget;
      o.defer_drift_solve = defer;
      RunOptions options;
      options.smoother = o;
      options.final_full_solve = false;
      int drift_solves = 0, windows = 0;
      bool full_due = false;  // the previous window took the sum past budget
      options.progress = [&](int k, int, const UpdateSummary& u) {
        drift_solves += u.drift_solve;
        if (u.kind != UpdateSummary::Kind::kWindow &&
            u.kind != UpdateSummary::Kind::kFull) {
          return;  // composed odometry: a pending full solve waits
        }
        if (full_due) {
          EXPECT_EQ(u.kind, UpdateSummary::Kind::kFull) << "step " << k;
          EXPECT_TRUE(u.drift_solve) << "step " << k;
        }
        full_due = false;
        windows += u.kind == UpdateSummary::Kind::kWindow;
        if (u.kind == UpdateSummary::Kind::kWindow) {
          // Accepted: inside the per-step test, and inside the budget unless
          // the full solve it calls for is deferred to the next step.
          EXPECT_LE(u.boundary_decrease, o.boundary_decrease_tolerance);
          if (budget > 0.0 && !defer) {
            EXPECT_LE(u.boundary_decrease, budget);
          }
          full_due = budget > 0.0 && defer && u.boundary_decrease > budget;
        }
        if (u.drift_solve) {
          EXPECT_EQ(u.kind, UpdateSummary::Kind::kFull);
        }
      };
      Smoother inc(o);
      RunSummary summary;
      ASSERT_TRUE(RunIncremental(sim.graph, options, &inc, &summary).ok());
      if (budget == 0.0) {
        EXPECT_EQ(drift_solves, 0);
        EXPECT_GT(windows, 20);
        windows_without_budget = windows;
      } else if (defer) {
        // Windows and full solves alternate: one full per forced window.
        EXPECT_GE(drift_solves, windows_without_budget / 3);
        EXPECT_GT(summary.full_steps, windows_without_budget / 3);
      } else {
        EXPECT_GE(drift_solves, windows_without_budget / 2);
        EXPECT_GT(summary.full_steps, windows_without_budget);
      }
    }
  }
}

// The builtin Levenberg-Marquardt follows Ceres' rules: on an incremental
// run with loops, robust losses and fixed-lag marginalisation (dense priors
// in the windows), every step takes the same decisions and reaches the same
// estimate as with every solve in Ceres.
TEST(SmootherTest, BuiltinSolverTakesCeresStepsAndDecisions) {
  Simulated sim = Simulate(200, 3, 12, 7);
  // Outlier loop closures under a Cauchy loss: a non-quadratic cost, so
  // some steps are rejected and the trust region shrinks and grows.
  std::vector<Edge> edges;
  for (const Edge& e : sim.graph.edges) {
    edges.push_back(e);
    if (e.kind == EdgeKind::kRelativePose && e.other == e.pose + 1 &&
        e.other % 17 == 0 && e.other >= 17) {
      Edge outlier = e;
      outlier.pose = e.other - 12;
      outlier.measurement = Eigen::Vector3d(2.5, -1.5, 1.2);
      edges.push_back(outlier);
    }
  }
  sim.graph.edges = edges;
  struct Step {
    UpdateSummary::Kind kind;
    int escalations, iterations;
    bool builtin;
    Eigen::Vector3d pose;
  };
  std::map<std::string, std::vector<Step>> runs;
  for (const char* solver : {"builtin", "ceres"}) {
    SmootherOptions o;
    ASSERT_TRUE(ParseIncrementalSolver(solver, &o).ok());
    ASSERT_TRUE(ParseFamilyLosses("loop=cauchy:1,landmark=huber:2", &o).ok());
    RunOptions options;
    options.smoother = o;
    options.final_full_solve = false;
    ASSERT_TRUE(
        ParseMarginalizationPolicy("lag:20", &options.marginalization).ok());
    Smoother smoother(o);
    std::vector<Step>& steps = runs[solver];
    options.progress = [&](int k, int, const UpdateSummary& u) {
      const SolveSummary& s =
          u.kind == UpdateSummary::Kind::kFull ? u.full : u.window;
      steps.push_back({u.kind, u.escalations, s.iterations, s.builtin,
                       smoother.Pose(sim.graph.poses[k].id)});
    };
    RunSummary summary;
    ASSERT_TRUE(RunIncremental(sim.graph, options, &smoother, &summary).ok());
  }
  const std::vector<Step>& a = runs["builtin"];
  const std::vector<Step>& b = runs["ceres"];
  ASSERT_EQ(a.size(), b.size());
  int builtin_solves = 0, windows = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    SCOPED_TRACE("step " + std::to_string(k));
    EXPECT_EQ(a[k].kind, b[k].kind);
    EXPECT_EQ(a[k].escalations, b[k].escalations);
    EXPECT_EQ(a[k].iterations, b[k].iterations);
    EXPECT_FALSE(b[k].builtin);
    EXPECT_LT((a[k].pose - b[k].pose).norm(), 1e-8);
    builtin_solves += a[k].builtin;
    windows += a[k].kind == UpdateSummary::Kind::kWindow;
  }
  EXPECT_GT(windows, 50);
  EXPECT_GT(builtin_solves, windows / 2);
  SmootherOptions bad;
  EXPECT_FALSE(ParseIncrementalSolver("gauss-newton", &bad).ok());
  bad.builtin_solver_max_tangent = -1;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
}

// max_window_landmarks holds the best-determined landmarks of a window on
// its boundary: the windows get smaller, the boundary test and the drift
// budget still guard them, and the run ends at the same optimum.
TEST(SmootherTest, WindowLandmarkCapShrinksWindowsAndKeepsTheOptimum) {
  const Simulated sim = Simulate(200, 2, 25, 11);
  std::map<int, double> mean_tangent;
  std::map<int, Estimate> final_estimate;
  for (int cap : {0, 1}) {
    SmootherOptions o;
    o.max_window_landmarks = cap;
    RunOptions options;
    options.smoother = o;
    options.final_full_solve = true;
    double tangent = 0;
    int windows = 0;
    options.progress = [&](int, int, const UpdateSummary& u) {
      if (u.kind != UpdateSummary::Kind::kWindow || u.escalations > 0) return;
      tangent += u.window.tangent_size;
      ++windows;
    };
    Smoother smoother(o);
    RunSummary summary;
    ASSERT_TRUE(RunIncremental(sim.graph, options, &smoother, &summary).ok());
    ASSERT_GT(windows, 50) << "cap " << cap;
    mean_tangent[cap] = tangent / windows;
    final_estimate[cap] = smoother.GetEstimate();
  }
  EXPECT_LT(mean_tangent[1], mean_tangent[0] - 2.0);
  for (const auto& [id, p] : final_estimate[0].poses) {
    EXPECT_LT((final_estimate[1].poses.at(id) - p).norm(), 1e-4) << id;
  }
  SmootherOptions bad;
  bad.max_window_landmarks = -1;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("max_window_landmarks"), std::string::npos);
}

TEST(SmootherTest, BadInputIsAnErrorAndLeavesTheEstimate) {
  Smoother s;
  ASSERT_TRUE(s.AddPose(0, Eigen::Vector3d::Zero()).ok());
  ASSERT_TRUE(s.AddPose(1, Eigen::Vector3d(1, 0, 0)).ok());
  ASSERT_TRUE(s.AddRelativePose(0, 1, Eigen::Vector3d(1, 0, 0),
                                Eigen::Matrix3d::Identity())
                  .ok());
  s.Solve();
  const Eigen::Vector3d before = s.Pose(1);

  Status st = s.AddPose(1, Eigen::Vector3d::Zero());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("duplicate pose 1"), std::string::npos)
      << st.message();
  st = s.AddPose(2, Eigen::Vector3d(NAN, 0, 0));
  EXPECT_FALSE(st.ok());
  st = s.AddRelativePose(0, 7, Eigen::Vector3d(1, 0, 0),
                         Eigen::Matrix3d::Identity());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("unknown pose 7"), std::string::npos)
      << st.message();
  Eigen::Matrix3d indefinite = Eigen::Matrix3d::Identity();
  indefinite(2, 2) = -1.0;
  st = s.AddRelativePose(0, 1, Eigen::Vector3d(5, 0, 0), indefinite);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("positive definite"), std::string::npos)
      << st.message();
  Eigen::Matrix3d with_nan = Eigen::Matrix3d::Identity();
  with_nan(0, 1) = NAN;
  EXPECT_FALSE(
      s.AddRelativePose(0, 1, Eigen::Vector3d(5, 0, 0), with_nan).ok());
  EXPECT_FALSE(s.AddRelativePose(0, 1, Eigen::Vector3d(INFINITY, 0, 0),
                                 Eigen::Matrix3d::Identity())
                   .ok());
  EXPECT_FALSE(s.AddPointObservation(0, 3, Eigen::Vector2d(1, 1),
                                     Eigen::Matrix2d::Identity())
                   .ok());
  ASSERT_TRUE(s.AddLandmark(3, LandmarkKind::kLine).ok());
  st = s.AddPointObservation(0, 3, Eigen::Vector2d(1, 1),
                             Eigen::Matrix2d::Identity());
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("wrong kind"), std::string::npos) << st.message();

  EXPECT_EQ(s.num_factors(), 1);
  s.Update();
  EXPECT_TRUE(s.Pose(1).isApprox(before, 1e-12));
}

// A wall mapped twice (landmarks 10 and 11), then merged: the result is the
// optimum of the problem where every observation went to landmark 10, for both
// incremental solvers. Bad merges are errors that change nothing.
TEST(SmootherTest, MergedLandmarkEqualsTheRightAssociation) {
  const Eigen::Vector2d wall(0.3, 2.0);  // world (alpha, d)
  const std::vector<Eigen::Vector3d> truth = {
      {0, 0, 0}, {1, 0.1, 0.1}, {2, 0.1, 0.2}, {3, -0.1, 0.1}};
  const Eigen::Vector3d noise(0.02, -0.01, 0.01);
  for (const char* solver : {"builtin", "ceres"}) {
    SCOPED_TRACE(solver);
    SmootherOptions o;
    ASSERT_TRUE(ParseIncrementalSolver(solver, &o).ok());
    // Observations with a small bias per pose, so the optimum is not truth.
    auto build = [&](Smoother* s, bool duplicate) {
      for (size_t k = 0; k < truth.size(); ++k) {
        ASSERT_TRUE(
            s->AddPose(k, truth[k] + (k > 0 ? noise : Eigen::Vector3d::Zero()))
                .ok());
        if (k > 0) {
          Eigen::Vector3d odo = Between<double>(truth[k - 1], truth[k]);
          odo(0) += 0.01 * k;
          ASSERT_TRUE(s->AddRelativePose(k - 1, k, odo,
                                         Eigen::Matrix3d::Identity() * 400)
                          .ok());
        }
      }
      ASSERT_TRUE(s->AddLandmark(10, LandmarkKind::kLine).ok());
      if (duplicate) {
        ASSERT_TRUE(s->AddLandmark(11, LandmarkKind::kLine).ok());
      }
      for (size_t k = 0; k < truth.size(); ++k) {
        Eigen::Vector2d z = ObserveLine<double>(truth[k], wall);
        z += Eigen::Vector2d(0.003 * (k % 2 ? 1 : -1), 0.01 * (k % 3) - 0.01);
        const LandmarkId id = duplicate && k >= 2 ? 11 : 10;
        ASSERT_TRUE(
            s->AddLineObservation(k, id, z, Eigen::Matrix2d::Identity() * 1e4)
                .ok());
      }
      s->Update();
    };
    Smoother right(o), merged(o);
    build(&right, false);
    build(&merged, true);
    right.Solve();
    EXPECT_EQ(merged.ActiveLandmarks(LandmarkKind::kLine).size(), 2u);

    // Errors first: nothing changes.
    const Eigen::Vector3d before = merged.Pose(3);
    EXPECT_FALSE(merged.MergeLandmark(11, 11).ok());
    EXPECT_FALSE(merged.MergeLandmark(11, 99).ok());
    const Eigen::Vector2d bad(NAN, 0);
    EXPECT_FALSE(merged.MergeLandmark(11, 10, &bad).ok());
    ASSERT_TRUE(merged.AddLandmark(12, LandmarkKind::kPoint).ok());
    Status st = merged.MergeLandmark(11, 12);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("not initialised"), std::string::npos)
        << st.message();
    ASSERT_TRUE(merged
                    .AddPointObservation(3, 12, Eigen::Vector2d(1, 1),
                                         Eigen::Matrix2d::Identity())
                    .ok());
    st = merged.MergeLandmark(11, 10);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("since the last Update"), std::string::npos)
        << st.message();
    merged.Update();
    st = merged.MergeLandmark(11, 12);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("different kinds"), std::string::npos)
        << st.message();
    EXPECT_EQ(merged.num_factors(), 3 + 4 + 1);
    EXPECT_TRUE(merged.Pose(3).isApprox(before, 1e-9));
    // The point landmark is not part of the comparison: give `right` one too.
    ASSERT_TRUE(right.AddLandmark(12, LandmarkKind::kPoint).ok());
    ASSERT_TRUE(right
                    .AddPointObservation(3, 12, Eigen::Vector2d(1, 1),
                                         Eigen::Matrix2d::Identity())
                    .ok());
    right.Solve();

    ASSERT_TRUE(merged.MergeLandmark(11, 10).ok());
    EXPECT_EQ(merged.MergedInto(11), 10);
    EXPECT_EQ(merged.MergedInto(10), -1);
    EXPECT_FALSE(merged.IsLandmarkMarginalised(11));
    EXPECT_EQ(merged.ActiveLandmarks(LandmarkKind::kLine),
              std::vector<LandmarkId>{10});
    EXPECT_EQ(merged.num_factors(), 3 + 4 + 1);
    // The incremental step alone reaches the right association's optimum
    // (4 poses: within one window), then a full solve changes nothing.
    const UpdateSummary u = merged.Update();
    EXPECT_NE(u.kind, UpdateSummary::Kind::kNothing);
    EXPECT_NE(u.kind, UpdateSummary::Kind::kComposed);
    for (size_t k = 0; k < truth.size(); ++k) {
      EXPECT_TRUE(merged.Pose(k).isApprox(right.Pose(k), 1e-5))
          << "after Update, pose " << k << ": " << merged.Pose(k).transpose()
          << " vs " << right.Pose(k).transpose();
    }
    EXPECT_TRUE(merged.Landmark(10).isApprox(right.Landmark(10), 1e-5));
    merged.Solve();
    EXPECT_NEAR(merged.Cost(), right.Cost(), 1e-9 * (1 + right.Cost()));
    for (size_t k = 0; k < truth.size(); ++k) {
      EXPECT_TRUE(merged.Pose(k).isApprox(right.Pose(k), 1e-6))
          << k << ": " << merged.Pose(k).transpose() << " vs "
          << right.Pose(k).transpose();
    }
    EXPECT_TRUE(merged.Landmark(10).isApprox(right.Landmark(10), 1e-6));
    EXPECT_TRUE(merged.Landmark(11).isApprox(merged.Landmark(10), 0.0));
    Eigen::MatrixXd a, b;
    ASSERT_TRUE(merged.MarginalCovariance({3}, {10}, &a).ok());
    ASSERT_TRUE(right.MarginalCovariance({3}, {10}, &b).ok());
    EXPECT_TRUE(a.isApprox(b, 1e-5)) << a << "\n" << b;
    // The merged landmark takes no new factors, and cannot come back.
    EXPECT_FALSE(merged
                     .AddLineObservation(3, 11, Eigen::Vector2d(0.1, 1),
                                         Eigen::Matrix2d::Identity())
                     .ok());
    st = merged.AddLandmark(11, LandmarkKind::kLine);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("merged into"), std::string::npos)
        << st.message();
    EXPECT_FALSE(merged.MergeLandmark(11, 10).ok());
    st = merged.MarginalCovariance({}, {11}, &a);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("merged into landmark 10"), std::string::npos)
        << st.message();
  }
}

TEST(SmootherTest, OdometryOnlyStepIsComposedExactly) {
  Smoother s;
  ASSERT_TRUE(s.AddPose(0, Eigen::Vector3d(1, 2, 0.5)).ok());
  const Eigen::Vector3d T_01(1.0, 0.2, 0.3);
  const Eigen::Vector3d T_12(0.5, -0.1, -2.9);
  // A deliberately wrong initial guess: composition replaces it.
  ASSERT_TRUE(s.AddPose(1, Eigen::Vector3d(50, 50, 0)).ok());
  ASSERT_TRUE(
      s.AddRelativePose(0, 1, T_01, Eigen::Matrix3d::Identity() * 10).ok());
  UpdateSummary u = s.Update();
  EXPECT_EQ(u.kind, UpdateSummary::Kind::kComposed);
  ASSERT_TRUE(s.AddPose(2, Eigen::Vector3d::Zero()).ok());
  ASSERT_TRUE(
      s.AddRelativePose(1, 2, T_12, Eigen::Matrix3d::Identity() * 10).ok());
  u = s.Update();
  EXPECT_EQ(u.kind, UpdateSummary::Kind::kComposed);
  const Eigen::Vector3d expected =
      Compose<double>(Compose<double>(Eigen::Vector3d(1, 2, 0.5), T_01), T_12);
  EXPECT_TRUE(s.Pose(2).isApprox(expected, 1e-12)) << s.Pose(2).transpose();
  EXPECT_NEAR(s.Cost(), 0.0, 1e-20);
  // A loop closure is not odometry-only: it needs a solve.
  ASSERT_TRUE(s.AddRelativePose(0, 2, Eigen::Vector3d(1.2, 0.5, 0.5),
                                Eigen::Matrix3d::Identity())
                  .ok());
  u = s.Update();
  EXPECT_NE(u.kind, UpdateSummary::Kind::kComposed);
  EXPECT_NE(u.kind, UpdateSummary::Kind::kNothing);
}

// With pose 0 held fixed at the identity and one odometry edge, the marginal
// covariance of pose 1 is J^-1 Omega^-1 J^-T with J = blockdiag(R_m^T, 1)
// (derivative of the g2o error at the optimum).
TEST(SmootherTest, MarginalCovarianceOfOneEdge) {
  Smoother s;
  const Eigen::Vector3d T_01(1.0, 0.5, 0.7);
  Eigen::Matrix3d information;
  information << 40, 5, 2, 5, 30, 1, 2, 1, 200;
  ASSERT_TRUE(s.AddPose(0, Eigen::Vector3d::Zero()).ok());
  ASSERT_TRUE(s.AddPose(1, T_01 + Eigen::Vector3d(0.1, -0.1, 0.05)).ok());
  ASSERT_TRUE(s.AddRelativePose(0, 1, T_01, information).ok());
  ASSERT_TRUE(s.Solve().converged);
  Eigen::MatrixXd cov;
  ASSERT_TRUE(s.MarginalCovariance({1}, {}, &cov).ok());
  Eigen::Matrix3d j_inv = Eigen::Matrix3d::Identity();
  j_inv.topLeftCorner<2, 2>() = Rotation2(T_01(2));
  const Eigen::Matrix3d expected =
      j_inv * information.inverse() * j_inv.transpose();
  EXPECT_TRUE(cov.isApprox(expected, 1e-6)) << cov << "\nvs\n" << expected;
}

TEST(SmootherTest, MarginalCovarianceRankDeficiencyIsAnError) {
  Smoother s;
  ASSERT_TRUE(s.AddPose(0, Eigen::Vector3d::Zero()).ok());
  ASSERT_TRUE(s.AddLandmark(5, LandmarkKind::kPoint).ok());
  // One bearing does not determine a point's depth.
  ASSERT_TRUE(s.AddBearing(0, 5, 0.3, 100.0).ok());
  s.Solve();
  Eigen::MatrixXd cov;
  Status st = s.MarginalCovariance({}, {5}, &cov);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("rank deficient"), std::string::npos)
      << st.message();
  EXPECT_FALSE(s.MarginalCovariance({42}, {}, &cov).ok());
}

TEST(SmootherTest, BatchRecoversTruthWithinNoise) {
  Simulated sim = Simulate(200, 2, 0, 7);
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunBatch(sim.graph, RunOptions(), &s, &run).ok());
  EXPECT_TRUE(run.converged) << run.message;
  EXPECT_LT(run.final_cost, run.initial_cost);
  // At the optimum 2*cost ~ chi2(m - n): residual dims minus free variables.
  const int m = 3 * run.factors;
  const int n = 3 * (run.poses - 1);
  const double dof = m - n;
  EXPECT_NEAR(2.0 * run.final_cost, dof, 5.0 * std::sqrt(2.0 * dof));
}

// Incremental processing ends where batch does (the final full solve starts
// from the incremental estimate); on a w100-sized graph (100 poses, ~300
// edges) and on a graph with landmarks.
TEST(SmootherTest, IncrementalEndsAtTheBatchOptimum) {
  for (int landmarks : {0, 12}) {
    Simulated sim = Simulate(100, 3, landmarks, 11);
    Smoother batch;
    RunSummary b;
    Graph g = sim.graph;
    for (LandmarkVertex& l : g.landmarks) {
      // Batch needs landmark initial values; take them from the first
      // observation through the composed initial poses.
      for (const Edge& e : g.edges) {
        if (e.kind == EdgeKind::kPoint && e.other == l.id) {
          l.initial = TransformPoint<double>(g.poses[e.pose].initial,
                                             e.measurement.head<2>());
          l.has_initial = true;
          break;
        }
      }
    }
    ASSERT_TRUE(RunBatch(g, RunOptions(), &batch, &b).ok());
    Smoother inc;
    RunSummary i;
    ASSERT_TRUE(RunIncremental(sim.graph, RunOptions(), &inc, &i).ok());
    EXPECT_GT(i.window_steps + i.full_steps, 10);
    EXPECT_NEAR(i.final_cost, b.final_cost, 1e-6 * b.final_cost)
        << "landmarks " << landmarks;

    // Both stop on the relative function tolerance (1e-10); the weakest
    // direction of this graph may still differ by ~1e-4 m at that point,
    // far below the odometry noise (0.05 m).
    for (int k = 0; k < 100; k += 9) {
      EXPECT_LT((inc.Pose(k) - batch.Pose(k)).norm(), 2e-3) << k;
    }
  }
}

// Before the final solve, each step's estimate must already be usable for
// data association and planning. At every 25th step we compare the newest
// pose with the optimum of the graph received so far, (a) relative to the
// pose 10 steps earlier — what association against recently seen landmarks
// and loop partners depends on — and (b) in the world frame, each as a
// Mahalanobis distance under the full-smoothing marginal covariance.
struct Tracking {
  double worst_relative = 0.0;
  double worst_absolute = 0.0;
};

Tracking MeasureTracking(const Simulated& sim,
                         const SmootherOptions& smoother_options) {
  RunOptions options;
  options.final_full_solve = false;
  options.smoother = smoother_options;
  Smoother inc(smoother_options);
  std::map<int, std::pair<Eigen::Vector3d, Eigen::Vector3d>> newest;
  options.progress = [&](int k, int, const UpdateSummary&) {
    if (k % 25 == 24) newest[k] = {inc.Pose(k - 10), inc.Pose(k)};
  };
  RunSummary i;
  EXPECT_TRUE(RunIncremental(sim.graph, options, &inc, &i).ok());
  Tracking t;
  for (const auto& [k, estimate] : newest) {
    Graph prefix = sim.graph;
    prefix.poses.resize(k + 1);
    prefix.edges.clear();
    for (const Edge& e : sim.graph.edges) {
      if (e.pose <= k && (IsLandmarkEdge(e.kind) || e.other <= k)) {
        prefix.edges.push_back(e);
      }
    }
    Smoother batch;
    RunSummary b;
    EXPECT_TRUE(RunBatch(prefix, RunOptions(), &batch, &b).ok());
    Eigen::MatrixXd cov;
    EXPECT_TRUE(batch.MarginalCovariance({k - 10, k}, {}, &cov).ok());
    // Relative pose T_{k-10,k} and its covariance by first-order propagation
    // through Between (numeric Jacobian: independent of the factor code).
    const Eigen::Vector3d a = batch.Pose(k - 10);
    const Eigen::Vector3d c = batch.Pose(k);
    Eigen::Matrix<double, 3, 6> J;
    for (int j = 0; j < 6; ++j) {
      Eigen::Matrix<double, 6, 1> h = Eigen::Matrix<double, 6, 1>::Zero();
      h(j) = 1e-6;
      Eigen::Vector3d d = Between<double>(a + h.head<3>(), c + h.tail<3>()) -
                          Between<double>(a - h.head<3>(), c - h.tail<3>());
      d(2) = WrapAngle(d(2));
      J.col(j) = d / 2e-6;
    }
    const Eigen::Matrix3d rel_cov = J * cov * J.transpose();
    Eigen::Vector3d dr = Between<double>(estimate.first, estimate.second) -
                         Between<double>(a, c);
    dr(2) = WrapAngle(dr(2));
    t.worst_relative =
        std::max(t.worst_relative, std::sqrt(dr.dot(rel_cov.inverse() * dr)));
    Eigen::Vector3d da = estimate.second - c;
    da(2) = WrapAngle(da(2));
    const Eigen::Matrix3d abs_cov = cov.bottomRightCorner<3, 3>();
    t.worst_absolute =
        std::max(t.worst_absolute, std::sqrt(da.dot(abs_cov.inverse() * da)));
  }
  return t;
}

TEST(SmootherTest, IncrementalEstimateTracksTheOptimum) {
  const Simulated sim = Simulate(300, 2, 20, 3);
  const Tracking t = MeasureTracking(sim, SmootherOptions());
  std::cout << "worst Mahalanobis distance of the newest pose to the optimum: "
            << "relative " << t.worst_relative << ", absolute "
            << t.worst_absolute << "\n";
  // Default options: within half a standard deviation of the optimum.
  EXPECT_LT(t.worst_relative, 0.5);
  EXPECT_LT(t.worst_absolute, 0.5);
  // The knob does what it says: a tighter boundary tolerance tracks closer.
  SmootherOptions tight;
  tight.boundary_decrease_tolerance = 0.01;
  const Tracking t_tight = MeasureTracking(sim, tight);
  EXPECT_LT(t_tight.worst_relative, 0.1);
  EXPECT_LT(t_tight.worst_relative, t.worst_relative);
}

}  // namespace
}  // namespace splam
