// Batch and incremental solves on the real / standard datasets. manhattan,
// intel and w100 come from ../shared/datasets (skipped with a message where it
// is absent); victoria_park is bundled in datasets/.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "datasets/format.h"
#include "datasets/initial_guess.h"
#include "solvers/graph_runner.h"

namespace splam {
namespace {

std::string SharedFile(const std::string& relative) {
  return std::string(SPLAM_SHARED_DATASETS_DIR) + "/" + relative;
}

bool Load(const std::string& path, Graph* graph) {
  Status s = ReadDataset(path, nullptr, graph);
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return false;
  s = CompleteInitialGuess(graph, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
  return s.ok();
}

#define SKIP_IF_ABSENT(path)                                        \
  if (!std::filesystem::exists(path))                               \
  GTEST_SKIP() << path                                              \
               << " is absent (the shared datasets are not here); " \
                  "skipping"

// Optima under the g2o error form, cost = 1/2 sum ||whitened r||^2 (GTSAM 4.3
// and Ceres reach the same values; see the reference table).
void ExpectBatchReaches(const std::string& relative, double optimum) {
  const std::string path = SharedFile(relative);
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << path
                 << " is absent (the shared datasets are not here); skipping";
  }
  Graph graph;
  ASSERT_TRUE(Load(path, &graph));
  Smoother smoother;
  RunSummary run;
  ASSERT_TRUE(RunBatch(graph, RunOptions(), &smoother, &run).ok());
  EXPECT_TRUE(run.converged) << run.message;
  EXPECT_NEAR(run.final_cost, optimum, 1e-4 * optimum);
}

TEST(RealDataTest, ManhattanBatchReachesTheOptimum) {
  ExpectBatchReaches("manhattan_g2o/manhattan.g2o", 1774.518);
}

TEST(RealDataTest, IntelBatchReachesTheOptimum) {
  ExpectBatchReaches("intel_g2o/intel.g2o", 22.5023);
}

TEST(RealDataTest, IntelIncrementalEndsAtTheOptimum) {
  const std::string path = SharedFile("intel_g2o/intel.g2o");
  SKIP_IF_ABSENT(path);
  Graph graph;
  ASSERT_TRUE(Load(path, &graph));
  Smoother smoother;
  RunSummary run;
  ASSERT_TRUE(RunIncremental(graph, RunOptions(), &smoother, &run).ok());
  EXPECT_NEAR(run.final_cost, 22.5023, 1e-4 * 22.5023);
  // Even before the final solve the incremental estimate is near the optimum.
  EXPECT_LT(run.cost_before_final_solve, 1.5 * 22.5023);
  EXPECT_GT(run.composed_steps, 0);
}

// w100.graph (TORO format, 100 poses, 300 edges): incremental and batch end at
// the same cost.
TEST(RealDataTest, W100IncrementalAndBatchAgree) {
  const std::string path = SharedFile("w100/w100.graph");
  SKIP_IF_ABSENT(path);
  Graph graph;
  ASSERT_TRUE(Load(path, &graph));
  ASSERT_EQ(graph.poses.size(), 100u);
  Smoother batch;
  RunSummary b;
  ASSERT_TRUE(RunBatch(graph, RunOptions(), &batch, &b).ok());
  Smoother inc;
  RunSummary i;
  ASSERT_TRUE(RunIncremental(graph, RunOptions(), &inc, &i).ok());
  EXPECT_TRUE(b.converged);
  EXPECT_NEAR(i.final_cost, b.final_cost, 1e-6 * b.final_cost + 1e-9);
}

// victoria_park: batch LM from composed odometry stalls far from the optimum
// (3092.06); incremental processing gets there.
TEST(RealDataTest, VictoriaParkIncrementalReachesTheOptimum) {
  const std::string path = std::string(SPLAM_SOURCE_DIR) +
                           "/datasets/victoria_park/victoria_park.txt";
  Graph graph;
  ASSERT_TRUE(Load(path, &graph));
  EXPECT_EQ(graph.poses.size(), 6969u);
  EXPECT_EQ(graph.landmarks.size(), 151u);
  Smoother smoother;
  RunSummary run;
  ASSERT_TRUE(RunIncremental(graph, RunOptions(), &smoother, &run).ok());
  EXPECT_TRUE(run.converged) << run.message;
  EXPECT_NEAR(run.final_cost, 3092.06, 1e-3 * 3092.06);
  EXPECT_LT(run.cost_before_final_solve, 1.1 * 3092.06);
}

}  // namespace
}  // namespace splam
