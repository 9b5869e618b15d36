#include "datasets/outliers.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "factors/angle.h"

namespace splam {
namespace {

// A 30-pose chain with 10 loop closures, each with its own information.
Graph Chain() {
  Graph g;
  g.source = "chain";
  for (int i = 0; i < 30; ++i) {
    PoseVertex p;
    p.id = 100 + i;
    g.poses.push_back(p);
    if (i > 0) {
      Edge e;
      e.pose = 100 + i - 1;
      e.other = 100 + i;
      g.edges.push_back(e);
    }
  }
  for (int k = 0; k < 10; ++k) {
    Edge e;
    e.pose = 100 + k;
    e.other = 100 + 20 + k;
    e.information = (k + 2.0) * Eigen::Matrix3d::Identity();
    g.edges.push_back(e);
  }
  return g;
}

TEST(OutliersTest, AddsTheFractionOfLoopClosuresBetweenNonAdjacentPoses) {
  Graph g = Chain();
  const size_t before = g.edges.size();
  FalseLoopClosureOptions o;
  o.fraction_of_loop_closures = 0.3;
  o.seed = 4;
  std::vector<size_t> added;
  ASSERT_TRUE(AddFalseLoopClosures(o, &g, &added).ok());
  ASSERT_EQ(added.size(), 3u);
  EXPECT_EQ(g.edges.size(), before + 3);
  for (size_t i : added) {
    const Edge& e = g.edges[i];
    EXPECT_EQ(e.kind, EdgeKind::kRelativePose);
    EXPECT_GT(std::abs(e.pose - e.other), 1);
    EXPECT_LE(e.measurement.head<2>().cwiseAbs().maxCoeff(),
              o.max_translation_m);
    EXPECT_LE(std::abs(e.measurement(2)), kPi);
    // The information of one of the true closures.
    const double scale = e.information(0, 0);
    EXPECT_TRUE(e.information.isApprox(scale * Eigen::Matrix3d::Identity()));
    EXPECT_GE(scale, 2.0);
    EXPECT_LE(scale, 11.0);
  }
}

TEST(OutliersTest, IsDeterministicPerSeed) {
  FalseLoopClosureOptions o;
  o.fraction_of_loop_closures = 1.0;
  Graph a = Chain(), b = Chain(), c = Chain();
  ASSERT_TRUE(AddFalseLoopClosures(o, &a, nullptr).ok());
  ASSERT_TRUE(AddFalseLoopClosures(o, &b, nullptr).ok());
  o.seed = 2;
  ASSERT_TRUE(AddFalseLoopClosures(o, &c, nullptr).ok());
  bool differs = false;
  for (size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].measurement, b.edges[i].measurement);
    EXPECT_EQ(a.edges[i].pose, b.edges[i].pose);
    differs = differs || a.edges[i].measurement != c.edges[i].measurement;
  }
  EXPECT_TRUE(differs);
}

TEST(OutliersTest, BadRequestsAreErrors) {
  Graph g = Chain();
  g.edges.resize(29);  // odometry only
  FalseLoopClosureOptions o;
  Status s = AddFalseLoopClosures(o, &g, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("chain"), std::string::npos) << s.message();
  g = Chain();
  o.fraction_of_loop_closures = -1;
  EXPECT_FALSE(AddFalseLoopClosures(o, &g, nullptr).ok());
  o.fraction_of_loop_closures = 0.1;
  o.max_translation_m = 0;
  EXPECT_FALSE(AddFalseLoopClosures(o, &g, nullptr).ok());
  EXPECT_EQ(g.edges.size(), Chain().edges.size());
}

}  // namespace
}  // namespace splam
