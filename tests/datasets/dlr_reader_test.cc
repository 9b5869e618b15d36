// Tests of datasets/dlr_reader: records and the frame change (DLR -Y forward,
// X right -> splam x forward, y left: a reflection, rotations change sign),
// bad input named by file:line, and on the real data (when ../shared is
// present) that the reflection is the consistent reading: at the smoothing
// optimum of the first 300 steps the landmark residuals match their stated
// covariances, and they do not if dPhi kept its sign.
#include "datasets/dlr_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "factors/point_factor.h"
#include "solvers/graph_runner.h"
#include "solvers/smoother.h"

namespace splam {
namespace {

using ::testing::HasSubstr;

Status Parse(const std::string& text, Graph* g, DlrReadReport* r = nullptr) {
  std::istringstream in(text);
  return ParseDlrSpatialCognition(in, "map.circles", g, r);
}

TEST(DlrReader, ReadsStepsAndLandmarksInSplamFrame) {
  const std::string text =
      "# header\r\n"
      "STEP img.0 0.01 -0.2 0.05 1e-4 0 2e-4 0 0 1e-3\r\n"
      "LANDMARK_C 0.5 -3.0 0.9 0.002 0.0001 0.004 6\r\n"
      "LANDMARK_C 0.1 -1.0 0.9 0.002 0 0.004 -1\r\n"
      "LANDMARK_C 0.2 -2.0 0.9 0.002 0 0.004 7 8\r\n";
  Graph g;
  DlrReadReport r;
  const Status s = Parse(text, &g, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r.steps, 1);
  EXPECT_EQ(r.observations, 2);
  EXPECT_EQ(r.unassociated_dropped, 1);
  EXPECT_EQ(r.multiple_ids, 1);
  ASSERT_EQ(g.poses.size(), 2u);
  EXPECT_TRUE(g.poses[0].has_initial);
  ASSERT_EQ(g.edges.size(), 3u);
  const Edge& odo = g.edges[0];
  EXPECT_EQ(odo.kind, EdgeKind::kRelativePose);
  // 0.2 m forward, 0.01 m to the right (= -0.01 left), dPhi sign flipped.
  EXPECT_NEAR(odo.measurement(0), 0.2, 1e-12);
  EXPECT_NEAR(odo.measurement(1), -0.01, 1e-12);
  EXPECT_NEAR(odo.measurement(2), -0.05, 1e-12);
  const Edge& lm = g.edges[1];
  EXPECT_EQ(lm.kind, EdgeKind::kPoint);
  EXPECT_EQ(lm.pose, 1);
  EXPECT_EQ(lm.other, 6);
  EXPECT_NEAR(lm.measurement(0), 3.0, 1e-12);
  EXPECT_NEAR(lm.measurement(1), -0.5, 1e-12);
  // Covariance: x_s = -Y so var(x_s) = cYY, cov(x_s, y_s) = cXY.
  const Eigen::Matrix2d c = lm.information.topLeftCorner<2, 2>().inverse();
  EXPECT_NEAR(c(0, 0), 0.004, 1e-12);
  EXPECT_NEAR(c(1, 1), 0.002, 1e-12);
  EXPECT_NEAR(c(0, 1), 0.0001, 1e-12);
  EXPECT_EQ(g.edges[2].other, 7);
}

TEST(DlrReader, BadInputNamesFileAndLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"STEP img 0 0 0 1 0 1 0 0\n", "map.circles:1: STEP needs"},
      {"STEP img 0 0 x 1 0 1 0 0 1\n", "dPhi is not a number"},
      {"STEP img 0 0 0 1 0 1 0 0 -1\n", "not positive definite"},
      {"STEP img 0 0 0 1 0 1 0 0 1\nLANDMARK_C 1 2 0.5 1 0 1\n",
       "map.circles:2: LANDMARK_C needs"},
      {"STEP img 0 0 0 1 0 1 0 0 1\nLANDMARK_C 1 2 0.5 1 0 1 2.5\n",
       "ID must be an integer"},
      {"STEP img 0 0 0 1 0 1 0 0 1\nLANDMARK_C 1 nan 0.5 1 0 1 3\n",
       "not finite"},
      {"STEPS img\n", "unknown tag"},
      {"# nothing\n", "no STEP record"},
  };
  for (const auto& [text, expected] : cases) {
    Graph g;
    g.source = "untouched";
    const Status s = Parse(text, &g);
    EXPECT_FALSE(s.ok()) << text;
    EXPECT_THAT(s.message(), HasSubstr(expected)) << s.message();
    EXPECT_EQ(g.source, "untouched");
  }
}

// Mean squared Mahalanobis residual of the point edges at the optimum.
double PointNis(const Graph& g) {
  RunOptions options;
  Smoother smoother(options.smoother);
  RunSummary summary;
  Status s = RunIncremental(g, options, &smoother, &summary);
  EXPECT_TRUE(s.ok()) << s.message();
  double sum = 0;
  int n = 0;
  for (const Edge& e : g.edges) {
    if (e.kind != EdgeKind::kPoint) continue;
    const Eigen::Vector2d r =
        ObservePoint<double>(smoother.Pose(e.pose),
                             Eigen::Vector2d(smoother.Landmark(e.other))) -
        e.measurement.head<2>();
    sum += r.dot(e.information.topLeftCorner<2, 2>() * r);
    ++n;
  }
  return sum / n;
}

TEST(DlrReader, RealDataReflectionIsTheConsistentReading) {
  const std::string path = std::string(SPLAM_SHARED_DATASETS_DIR) +
                           "/dlr_spatial_cognition/map.circles";
  std::ifstream in(path);
  if (!in) GTEST_SKIP() << "DLR Spatial Cognition data not found at " << path;
  // The first 300 steps.
  std::stringstream prefix;
  std::string line;
  int steps = 0;
  while (std::getline(in, line)) {
    if (line.rfind("STEP", 0) == 0 && ++steps > 300) break;
    prefix << line << "\n";
  }
  Graph g;
  const Status s = ParseDlrSpatialCognition(prefix, path, &g);
  ASSERT_TRUE(s.ok()) << s.message();
  const double nis = PointNis(g);
  // With the wrong rotation sense (dPhi kept as is) nothing fits.
  Graph wrong = g;
  for (Edge& e : wrong.edges) {
    if (e.kind == EdgeKind::kRelativePose) e.measurement(2) *= -1.0;
  }
  const double nis_wrong = PointNis(wrong);
  RecordProperty("nis", std::to_string(nis));
  RecordProperty("nis_wrong", std::to_string(nis_wrong));
  EXPECT_LT(nis, 3.0);  // 2 DOF: 2 if the stated covariances were exact
  EXPECT_GT(nis_wrong, 3.0 * nis);  // measured: 1.27 vs 6.04
}

}  // namespace
}  // namespace splam
