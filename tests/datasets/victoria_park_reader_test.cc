#include "datasets/victoria_park_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <sstream>
#include <string>

namespace splam {
namespace {

using ::testing::HasSubstr;

Status Parse(const std::string& text, Graph* graph) {
  std::istringstream in(text);
  return ParseVictoriaPark(in, "vp.txt", graph);
}

TEST(VictoriaParkReaderTest, ReadsOdometryAndLandmarks) {
  const std::string text =
      "# header\n"
      "ODOMETRY 0 1 0.5 0.01 0.02 0.04 0.001 0.002 0.09 0.003 0.16\n"
      "LANDMARK 1 2 11.5 -3.2 0.4 0.1 0.5\n"
      "ODOMETRY 1 3 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n"
      "LANDMARK 3 2 11.0 -3.1 0.4 0 0.4\n";
  Graph graph;
  const Status s = Parse(text, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.source, "vp.txt");
  ASSERT_EQ(graph.poses.size(), 3u);
  EXPECT_EQ(graph.poses[0].id, 0);
  EXPECT_EQ(graph.poses[1].id, 1);
  EXPECT_EQ(graph.poses[2].id, 3);
  for (const PoseVertex& pose : graph.poses) EXPECT_FALSE(pose.has_initial);
  ASSERT_EQ(graph.landmarks.size(), 1u);
  EXPECT_EQ(graph.landmarks[0].id, 2);
  EXPECT_EQ(graph.landmarks[0].kind, LandmarkKind::kPoint);
  EXPECT_FALSE(graph.landmarks[0].has_initial);
  ASSERT_EQ(graph.edges.size(), 4u);

  const Edge& odometry = graph.edges[0];
  EXPECT_EQ(odometry.kind, EdgeKind::kRelativePose);
  EXPECT_EQ(odometry.pose, 0);
  EXPECT_EQ(odometry.other, 1);
  EXPECT_EQ(odometry.measurement, Eigen::Vector3d(0.5, 0.01, 0.02));
  EXPECT_EQ(odometry.source_line, 2);
  Eigen::Matrix3d covariance;
  covariance << 0.04, 0.001, 0.002, 0.001, 0.09, 0.003, 0.002, 0.003, 0.16;
  EXPECT_TRUE((odometry.information * covariance)
                  .isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_EQ(odometry.information, odometry.information.transpose());

  const Edge& landmark = graph.edges[1];
  EXPECT_EQ(landmark.kind, EdgeKind::kPoint);
  EXPECT_EQ(landmark.pose, 1);
  EXPECT_EQ(landmark.other, 2);
  EXPECT_EQ(landmark.measurement.head<2>(), Eigen::Vector2d(11.5, -3.2));
  Eigen::Matrix2d covariance2;
  covariance2 << 0.4, 0.1, 0.1, 0.5;
  EXPECT_TRUE((landmark.information.topLeftCorner<2, 2>() * covariance2)
                  .isApprox(Eigen::Matrix2d::Identity(), 1e-12));
}

struct BadInput {
  const char* name;
  const char* text;
  std::vector<const char*> expected;
};

class VictoriaParkBadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(VictoriaParkBadInputTest, ReportsFileLineAndWhat) {
  const BadInput& input = GetParam();
  Graph graph;
  graph.source = "untouched";
  const Status s = Parse(input.text, &graph);
  ASSERT_FALSE(s.ok());
  for (const char* part : input.expected) {
    EXPECT_THAT(s.message(), HasSubstr(part));
  }
  EXPECT_EQ(graph.source, "untouched");
  EXPECT_TRUE(graph.poses.empty());
  EXPECT_TRUE(graph.edges.empty());
}

const BadInput kBadInputs[] = {
    {"Empty", "", {"vp.txt:1: ", "no ODOMETRY or LANDMARK line"}},
    {"OnlyComments", "# a\n# b\n", {"vp.txt:2: ", "no ODOMETRY or LANDMARK"}},
    {"TruncatedOdometry",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0\n",
     {"vp.txt:1: ", "truncated ODOMETRY line", "expected 11 fields", "got 10"}},
    {"TruncatedLandmark",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\nLANDMARK 1 2 11 -3 0.4 0\n",
     {"vp.txt:2: ", "truncated LANDMARK line", "c_xx c_xy c_yy", "got 6"}},
    {"TrailingGarbage",
     "LANDMARK 1 2 11 -3 0.4 0 0.4 x\n",
     {"vp.txt:1: ", "trailing garbage after the 7 fields of LANDMARK", "'x'"}},
    {"NotANumber",
     "ODOMETRY 0 1 half 0 0 1e-4 0 0 4e-6 0 4e-6\n",
     {"vp.txt:1: ", "ODOMETRY field dx is not a number: 'half'"}},
    {"NonIntegerId",
     "ODOMETRY 0 1.0 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n",
     {"vp.txt:1: ", "ODOMETRY field j is not an integer id: '1.0'"}},
    {"NaN",
     "LANDMARK 1 2 nan -3 0.4 0 0.4\n",
     {"vp.txt:1: ", "LANDMARK field x is NaN or Inf: 'nan'"}},
    {"InfCovariance",
     "ODOMETRY 0 1 0.5 0 0 inf 0 0 4e-6 0 4e-6\n",
     {"vp.txt:1: ", "ODOMETRY field c_xx is NaN or Inf"}},
    {"NotPositiveDefiniteOdometry",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 -4e-6 0 4e-6\n",
     {"vp.txt:1: ", "ODOMETRY covariance is not positive definite"}},
    {"ZeroCovariance",
     "ODOMETRY 0 1 0.5 0 0 0 0 0 0 0 0\n",
     {"vp.txt:1: ", "ODOMETRY covariance is not positive definite"}},
    {"NotPositiveDefiniteLandmark",
     "LANDMARK 1 2 11 -3 0.4 0.5 0.4\n",
     {"vp.txt:1: ", "LANDMARK covariance is not positive definite"}},
    {"SelfEdge",
     "ODOMETRY 4 4 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n",
     {"vp.txt:1: ", "self-edge: ODOMETRY from pose 4 to itself"}},
    {"LandmarkIdUsedAsPose",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n"
     "LANDMARK 1 2 11 -3 0.4 0 0.4\n"
     "ODOMETRY 1 2 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\n",
     {"vp.txt:3: ", "id 2 is used as a pose here but as a landmark at line 2"}},
    {"PoseIdUsedAsLandmark",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\nLANDMARK 1 0 11 -3 0.4 0 "
     "0.4\n",
     {"vp.txt:2: ", "id 0 is used as a landmark here but as a pose at line 1"}},
    {"LandmarkSeenFromItself",
     "LANDMARK 3 3 11 -3 0.4 0 0.4\n",
     {"vp.txt:1: ", "id 3 is used as a landmark here but as a pose"}},
    {"UnknownTag",
     "ODOMETRY 0 1 0.5 0 0 1e-4 0 0 4e-6 0 4e-6\nGPS 1 2\n",
     {"vp.txt:2: ", "unknown tag 'GPS'"}},
    {"G2oTag", "VERTEX_SE2 0 0 0 0\n", {"vp.txt:1: ", "unknown tag"}},
};

INSTANTIATE_TEST_SUITE_P(AllBadInputs, VictoriaParkBadInputTest,
                         ::testing::ValuesIn(kBadInputs),
                         [](const ::testing::TestParamInfo<BadInput>& info) {
                           return std::string(info.param.name);
                         });

TEST(VictoriaParkReaderTest, MissingFileIsAnError) {
  Graph graph;
  const Status s = ReadVictoriaPark("/nonexistent/vp.txt", &graph);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("cannot open '/nonexistent/vp.txt'"));
}

TEST(VictoriaParkReaderTest, BundledFile) {
  const std::string path = std::string(SPLAM_SOURCE_DIR) +
                           "/datasets/victoria_park/victoria_park.txt";
  Graph graph;
  const Status s = ReadVictoriaPark(path, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.poses.size(), 6969u);
  EXPECT_EQ(graph.landmarks.size(), 151u);
  int odometry = 0;
  int landmark = 0;
  for (const Edge& edge : graph.edges) {
    if (edge.kind == EdgeKind::kRelativePose) ++odometry;
    if (edge.kind == EdgeKind::kPoint) ++landmark;
  }
  EXPECT_EQ(odometry, 6968);
  EXPECT_EQ(landmark, 3640);
  // Covariance diag(1e-4, 4e-6, 4e-6) -> information diag(1e4, 2.5e5, 2.5e5).
  const Edge& first = graph.edges[0];
  ASSERT_EQ(first.kind, EdgeKind::kRelativePose);
  EXPECT_TRUE(first.information.isApprox(
      Eigen::Vector3d(1e4, 2.5e5, 2.5e5).asDiagonal().toDenseMatrix(), 1e-12));
  // Line 5: "LANDMARK 4 5 11.5387 -3.2007 0.4 0 0.4".
  EXPECT_EQ(graph.landmarks[0].id, 5);
  EXPECT_EQ(graph.edges[4].kind, EdgeKind::kPoint);
  EXPECT_EQ(graph.edges[4].pose, 4);
  EXPECT_EQ(graph.edges[4].source_line, 5);
  EXPECT_EQ(graph.edges[4].measurement.head<2>(),
            Eigen::Vector2d(11.5387, -3.2007));
}

}  // namespace
}  // namespace splam
