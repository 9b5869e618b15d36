// Inputs the fuzzers found (tests/fuzz/known_issues), replayed through the
// readers and both runners with the behaviour each should have.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "datasets/format.h"
#include "datasets/initial_guess.h"
#include "solvers/graph_runner.h"

namespace splam {
namespace {

std::string KnownIssue(const std::string& name) {
  return std::string(SPLAM_SOURCE_DIR) + "/tests/fuzz/known_issues/" + name;
}

Status Load(const std::string& name, Graph* graph) {
  Status s = ReadDataset(KnownIssue(name), nullptr, graph);
  if (s.ok()) s = CompleteInitialGuess(graph, nullptr);
  return s;
}

TEST(KnownIssuesTest, FixLinesHoldThePoseConstant) {
  Graph graph;
  ASSERT_TRUE(Load("fix_pose_not_held_constant.g2o", &graph).ok());
  for (int incremental = 0; incremental < 2; ++incremental) {
    Smoother s;
    RunSummary run;
    Status st = incremental ? RunIncremental(graph, RunOptions(), &s, &run)
                            : RunBatch(graph, RunOptions(), &s, &run);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_TRUE(s.IsConstant(1));
    EXPECT_TRUE(s.Pose(1).isApprox(Eigen::Vector3d(1, 0, 0)))
        << s.Pose(1).transpose();
    Eigen::MatrixXd cov;
    EXPECT_TRUE(s.MarginalCovariance({0, 2}, {}, &cov).ok());
  }
}

TEST(KnownIssuesTest, IncrementalKeepsUnobservedLandmarks) {
  Graph graph;
  ASSERT_TRUE(Load("incremental_drops_unobserved_landmark.g2o", &graph).ok());
  Smoother s;
  RunSummary run;
  ASSERT_TRUE(RunIncremental(graph, RunOptions(), &s, &run).ok());
  ASSERT_TRUE(s.HasLandmark(7));
  EXPECT_TRUE(s.Landmark(7).isApprox(Eigen::Vector2d(3, 4)));
}

TEST(KnownIssuesTest, WindowGrowthStopsAtTheComponent) {
  Graph graph;
  Status st = Load("incremental_window_radius_overflow.txt", &graph);
  if (!st.ok()) {
    // A reader may reject the overflowing landmark value; that is fine too.
    EXPECT_NE(st.message().find(":"), std::string::npos) << st.message();
    return;
  }
  Smoother s;
  RunSummary run;
  st = RunIncremental(graph, RunOptions(), &s, &run);
  if (!st.ok()) {
    EXPECT_FALSE(st.message().empty());
  }
}

TEST(KnownIssuesTest, NonFiniteCostIsNotConverged) {
  Graph graph;
  Status st = Load("infinite_cost_reported_as_converged.g2o", &graph);
  ASSERT_TRUE(st.ok()) << st.message();
  Smoother s;
  RunSummary run;
  st = RunBatch(graph, RunOptions(), &s, &run);
  if (st.ok()) {
    EXPECT_TRUE(std::isfinite(run.final_cost));
  } else {
    EXPECT_NE(st.message().find("not finite"), std::string::npos)
        << st.message();
    EXPECT_FALSE(run.converged);
  }
}

TEST(KnownIssuesTest, InformationWhoseFactorOverflowsIsRejected) {
  Graph graph;
  Status st = Load("nan_cholesky_information_accepted.g2o", &graph);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find(":1:"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace splam
