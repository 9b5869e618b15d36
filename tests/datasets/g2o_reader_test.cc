#include "datasets/g2o_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace splam {
namespace {

using ::testing::HasSubstr;

Status Parse(const std::string& text, Graph* graph,
             G2oReadSummary* summary = nullptr) {
  std::istringstream in(text);
  return ParseG2o(in, "test.g2o", graph, summary);
}

std::string SharedFile(const std::string& relative) {
  return std::string(SPLAM_SHARED_DATASETS_DIR) + "/" + relative;
}

TEST(G2oReaderTest, ReadsEveryG2oTag) {
  const std::string text =
      "# a comment line\n"
      "\n"
      "VERTEX_SE2 0 0 0 0\n"
      "VERTEX_SE2 1 1.5 -2 0.25   # trailing comment\r\n"
      "VERTEX_XY 7 3 4\n"
      "\t EDGE_SE2 0 1 1.5 -2 0.25 10 1 2 20 3 30\n"
      "EDGE_SE2_XY 1 7 0.5 0.75 4 0.5 5\n"
      "EDGE_SE2_PRIOR 0 0.1 0.2 0.3 100 0 0 100 0 1000\n"
      "FIX 0\n";
  Graph graph;
  G2oReadSummary summary;
  const Status s = Parse(text, &graph, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.source, "test.g2o");
  ASSERT_EQ(graph.poses.size(), 2u);
  EXPECT_EQ(graph.poses[1].id, 1);
  EXPECT_TRUE(graph.poses[1].has_initial);
  EXPECT_EQ(graph.poses[1].initial, Eigen::Vector3d(1.5, -2, 0.25));
  ASSERT_EQ(graph.landmarks.size(), 1u);
  EXPECT_EQ(graph.landmarks[0].id, 7);
  EXPECT_EQ(graph.landmarks[0].kind, LandmarkKind::kPoint);
  EXPECT_TRUE(graph.landmarks[0].has_initial);
  EXPECT_EQ(graph.landmarks[0].initial, Eigen::Vector2d(3, 4));
  ASSERT_EQ(graph.edges.size(), 3u);

  const Edge& odometry = graph.edges[0];
  EXPECT_EQ(odometry.kind, EdgeKind::kRelativePose);
  EXPECT_EQ(odometry.pose, 0);
  EXPECT_EQ(odometry.other, 1);
  EXPECT_EQ(odometry.measurement, Eigen::Vector3d(1.5, -2, 0.25));
  Eigen::Matrix3d expected;
  expected << 10, 1, 2, 1, 20, 3, 2, 3, 30;
  EXPECT_EQ(odometry.information, expected);
  EXPECT_EQ(odometry.source_line, 6);

  const Edge& point = graph.edges[1];
  EXPECT_EQ(point.kind, EdgeKind::kPoint);
  EXPECT_EQ(point.pose, 1);
  EXPECT_EQ(point.other, 7);
  EXPECT_EQ(point.measurement.head<2>(), Eigen::Vector2d(0.5, 0.75));
  Eigen::Matrix2d expected2;
  expected2 << 4, 0.5, 0.5, 5;
  EXPECT_EQ(Eigen::Matrix2d(point.information.topLeftCorner<2, 2>()),
            expected2);

  const Edge& prior = graph.edges[2];
  EXPECT_EQ(prior.kind, EdgeKind::kPosePrior);
  EXPECT_EQ(prior.pose, 0);
  EXPECT_EQ(prior.measurement, Eigen::Vector3d(0.1, 0.2, 0.3));
  EXPECT_EQ(prior.information,
            Eigen::Vector3d(100, 100, 1000).asDiagonal().toDenseMatrix());

  EXPECT_EQ(graph.fixed_poses, std::vector<PoseId>{0});
  EXPECT_EQ(summary.equiv_ignored, 0);
}

TEST(G2oReaderTest, ToroEdge2UsesToroInformationOrder) {
  // TORO: I11 I12 I22 I33 I13 I23 (gtsam dataset.cpp, NoiseFormatTORO).
  Graph graph;
  const Status s = Parse(
      "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\n"
      "EDGE2 0 1 1 0 0 10 1 20 30 2 3\n",
      &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(graph.edges.size(), 1u);
  Eigen::Matrix3d expected;
  expected << 10, 1, 2, 1, 20, 3, 2, 3, 30;
  EXPECT_EQ(graph.edges[0].information, expected);
}

TEST(G2oReaderTest, EquivIsIgnoredAndCounted) {
  Graph graph;
  G2oReadSummary summary;
  const Status s = Parse(
      "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEQUIV 1 0\nEQUIV 0 1\n"
      "EDGE2 0 1 1 0 0 1 0 1 1 0 0\n",
      &graph, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.equiv_ignored, 2);
  EXPECT_EQ(graph.poses.size(), 2u);
  EXPECT_EQ(graph.edges.size(), 1u);
}

TEST(G2oReaderTest, PosesWithoutVerticesAreCreatedInOrderOfAppearance) {
  Graph graph;
  const Status s = Parse(
      "EDGE_SE2 5 3 1 0 0 1 0 0 1 0 1\n"
      "EDGE_SE2 3 9 1 0 0 1 0 0 1 0 1\n"
      "EDGE_SE2_XY 9 100 1 2 1 0 1\n",
      &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(graph.poses.size(), 3u);
  EXPECT_EQ(graph.poses[0].id, 5);
  EXPECT_EQ(graph.poses[1].id, 3);
  EXPECT_EQ(graph.poses[2].id, 9);
  for (const PoseVertex& pose : graph.poses) EXPECT_FALSE(pose.has_initial);
  ASSERT_EQ(graph.landmarks.size(), 1u);
  EXPECT_EQ(graph.landmarks[0].id, 100);
  EXPECT_FALSE(graph.landmarks[0].has_initial);
}

TEST(G2oReaderTest, VerticesMayFollowTheirEdges) {
  Graph graph;
  const Status s = Parse(
      "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nVERTEX_SE2 1 1 0 0\n"
      "VERTEX_SE2 0 0 0 0\n",
      &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(graph.poses.size(), 2u);
  EXPECT_EQ(graph.poses[0].id, 1);
  EXPECT_TRUE(graph.poses[0].has_initial);
}

TEST(G2oReaderTest, AcceptsExponentsAndSigns) {
  Graph graph;
  const Status s = Parse("VERTEX_SE2 0 +1.5e2 -2E-3 .5\n", &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.poses[0].initial, Eigen::Vector3d(150, -0.002, 0.5));
}

struct BadInput {
  const char* name;
  const char* text;
  std::vector<const char*> expected;  // substrings of the error message
};

class G2oReaderBadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(G2oReaderBadInputTest, ReportsFileLineAndWhat) {
  const BadInput& input = GetParam();
  Graph graph;
  graph.source = "untouched";
  graph.poses.resize(1);
  graph.poses[0].id = 42;
  const Status s = Parse(input.text, &graph);
  ASSERT_FALSE(s.ok());
  for (const char* part : input.expected) {
    EXPECT_THAT(s.message(), HasSubstr(part));
  }
  // On error the output graph is left untouched.
  EXPECT_EQ(graph.source, "untouched");
  ASSERT_EQ(graph.poses.size(), 1u);
  EXPECT_EQ(graph.poses[0].id, 42);
  EXPECT_TRUE(graph.edges.empty());
}

const BadInput kBadInputs[] = {
    {"EmptyFile", "", {"test.g2o:1: ", "no vertex and no edge"}},
    {"OnlyComments",
     "# nothing\n\n   # here\n",
     {"test.g2o:3: ", "no vertex and no edge"}},
    {"OnlyFix", "FIX 0\n", {"test.g2o:1: ", "no vertex and no edge"}},
    {"TruncatedEdge",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n",
     {"test.g2o:3: ", "truncated EDGE_SE2 line", "expected 11 fields",
      "got 10"}},
    {"TruncatedVertex",
     "VERTEX_SE2 0 1 2\n",
     {"test.g2o:1: ", "truncated VERTEX_SE2 line", "id x y theta", "got 3"}},
    {"TruncatedEdge2",
     "EDGE2 0 1 1 0 0 1 0 1\n",
     {"test.g2o:1: ", "truncated EDGE2 line", "I11 I12 I22 I33 I13 I23"}},
    {"TruncatedFix",
     "VERTEX_SE2 0 0 0 0\nFIX\n",
     {"test.g2o:2: ", "truncated FIX line"}},
    {"TruncatedEquiv",
     "VERTEX2 0 0 0 0\nEQUIV 1\n",
     {"test.g2o:2: ", "truncated EQUIV line"}},
    {"NotANumber",
     "VERTEX_SE2 0 abc 0 0\n",
     {"test.g2o:1: ", "VERTEX_SE2 field x is not a number: 'abc'"}},
    {"NumberWithJunk",
     "VERTEX_SE2 0 0.5x 0 0\n",
     {"test.g2o:1: ", "field x is not a number: '0.5x'"}},
    {"CommaDecimal",
     "VERTEX_SE2 0 0,5 0 0\n",
     {"test.g2o:1: ", "field x is not a number: '0,5'"}},
    {"NonIntegerId",
     "VERTEX_SE2 1.5 0 0 0\n",
     {"test.g2o:1: ", "VERTEX_SE2 field id is not an integer id: '1.5'"}},
    {"NonIntegerFixId",
     "VERTEX_SE2 0 0 0 0\nFIX zero\n",
     {"test.g2o:2: ", "FIX field 1 is not an integer id: 'zero'"}},
    {"TrailingGarbage",
     "VERTEX_SE2 0 0 0 0 extra\n",
     {"test.g2o:1: ", "trailing garbage after the 4 fields of VERTEX_SE2",
      "'extra'"}},
    {"TrailingNumber",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
     "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1 7\n",
     {"test.g2o:3: ", "trailing garbage after the 11 fields of EDGE_SE2",
      "'7'"}},
    {"NaNInVertex",
     "VERTEX_SE2 0 nan 0 0\n",
     {"test.g2o:1: ", "VERTEX_SE2 field x is NaN or Inf: 'nan'"}},
    {"InfInInformation",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
     "EDGE_SE2 0 1 1 0 0 1 0 0 inf 0 1\n",
     {"test.g2o:3: ", "EDGE_SE2 field I22 is NaN or Inf: 'inf'"}},
    {"NegativeInfInMeasurement",
     "EDGE_SE2 0 1 -inf 0 0 1 0 0 1 0 1\n",
     {"test.g2o:1: ", "EDGE_SE2 field dx is NaN or Inf: '-inf'"}},
    {"OutOfRange",
     "VERTEX_SE2 0 1e999 0 0\n",
     {"test.g2o:1: ", "field x is out of the range of a double: '1e999'"}},
    {"NotPositiveDefinite",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
     "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 -1\n",
     {"test.g2o:3: ", "EDGE_SE2 information is not positive definite"}},
    {"ZeroInformation",
     "EDGE_SE2 0 1 1 0 0 0 0 0 0 0 0\n",
     {"test.g2o:1: ", "EDGE_SE2 information is not positive definite"}},
    {"IndefiniteOffDiagonal",
     "EDGE_SE2 0 1 1 0 0 1 2 0 1 0 1\n",
     {"test.g2o:1: ", "information is not positive definite"}},
    {"TorOrderReadAsG2o",
     "EDGE_SE2 0 1 1 0 0 1 0 1 1 0 0\n",
     {"test.g2o:1: ", "information is not positive definite"}},
    {"Edge2NotPositiveDefinite",
     "EDGE2 0 1 1 0 0 1 0 1 0 0 0\n",
     {"test.g2o:1: ", "EDGE2 information is not positive definite"}},
    {"PointNotPositiveDefinite",
     "EDGE_SE2_XY 0 1 1 1 1 2 1\n",
     {"test.g2o:1: ", "EDGE_SE2_XY information is not positive definite"}},
    {"PriorNotPositiveDefinite",
     "EDGE_SE2_PRIOR 0 1 1 1 -1 0 0 1 0 1\n",
     {"test.g2o:1: ", "EDGE_SE2_PRIOR information is not positive definite"}},
    {"EdgeToUnknownPose",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
     "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 1 9 1 0 0 1 0 0 1 0 1\n",
     {"test.g2o:4: ", "edge to unknown id 9"}},
    {"PriorOnUnknownPose",
     "VERTEX_SE2 0 0 0 0\nEDGE_SE2_PRIOR 3 0 0 0 1 0 0 1 0 1\n",
     {"test.g2o:2: ", "edge to unknown id 3"}},
    {"EdgeToUnknownLandmark",
     "VERTEX_SE2 0 0 0 0\nVERTEX_XY 5 1 1\nEDGE_SE2_XY 0 6 1 1 1 0 1\n",
     {"test.g2o:3: ", "edge to unknown id 6"}},
    {"DuplicateVertex",
     "VERTEX_SE2 0 0 0 0\n\nVERTEX_SE2 0 1 1 1\n",
     {"test.g2o:3: ", "duplicate vertex id 0 (first declared at line 1)"}},
    {"DuplicateIdAcrossKinds",
     "VERTEX_SE2 3 0 0 0\nVERTEX_XY 3 1 1\n",
     {"test.g2o:2: ", "duplicate vertex id 3"}},
    {"SelfEdge",
     "EDGE_SE2 4 4 1 0 0 1 0 0 1 0 1\n",
     {"test.g2o:1: ", "self-edge: EDGE_SE2 from id 4 to itself"}},
    {"SelfEdge2",
     "EDGE2 4 4 1 0 0 1 0 1 1 0 0\n",
     {"test.g2o:1: ", "self-edge: EDGE2 from id 4 to itself"}},
    {"PoseUsedAsLandmark",
     "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2_XY 0 1 1 1 1 0 1\n",
     {"test.g2o:2: ", "id 1 is used as a landmark here but is a pose"}},
    {"LandmarkUsedAsPose",
     "VERTEX_XY 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n",
     {"test.g2o:2: ", "id 1 is used as a pose here but is a landmark",
      "declared at line 1"}},
    {"FixOfUnknownPose",
     "VERTEX_SE2 0 0 0 0\nFIX 0 5\n",
     {"test.g2o:2: ", "FIX of unknown pose id 5"}},
    {"UnknownTag",
     "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n",
     {"test.g2o:2: ", "unknown tag 'VERTEX_SE3:QUAT'"}},
    {"LowercaseTag",
     "vertex_se2 0 0 0 0\n",
     {"test.g2o:1: ", "unknown tag 'vertex_se2'"}},
    {"VictoriaParkTag",
     "ODOMETRY 0 1 1 0 0 1 0 0 1 0 1\n",
     {"test.g2o:1: ", "unknown tag 'ODOMETRY'"}},
    {"BinaryGarbage",
     "\x01\x02\xff\xfe 1 2\n",
     {"test.g2o:1: ", "unknown tag '\\x01\\x02\\xff\\xfe'"}},
    {"LongGarbageIsShortened",
     "VERTEX_SE2 0 0123456789012345678901234567890123456789TAIL 0 0\n",
     {"test.g2o:1: ",
      "not a number: '0123456789012345678901234567890123456789...'"}},
    {"NaNUppercase",
     "VERTEX_SE2 0 0 NaN 0\n",
     {"test.g2o:1: ", "VERTEX_SE2 field y is NaN or Inf: 'NaN'"}},
};

INSTANTIATE_TEST_SUITE_P(AllBadInputs, G2oReaderBadInputTest,
                         ::testing::ValuesIn(kBadInputs),
                         [](const ::testing::TestParamInfo<BadInput>& info) {
                           return std::string(info.param.name);
                         });

TEST(G2oReaderTest, MissingFileIsAnError) {
  Graph graph;
  const Status s = ReadG2o("/nonexistent/dir/none.g2o", &graph);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(),
              HasSubstr("cannot open '/nonexistent/dir/none.g2o'"));
  EXPECT_THAT(s.message(), HasSubstr("No such file or directory"));
}

TEST(G2oReaderTest, DirectoryIsAnError) {
  Graph graph;
  const Status s = ReadG2o(SPLAM_SOURCE_DIR, &graph);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("is a directory"));
}

TEST(G2oReaderTest, ErrorNamesTheFilePath) {
  const std::string path = ::testing::TempDir() + "/g2o_reader_test_bad.g2o";
  {
    std::ofstream out(path);
    out << "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 0 0 0\n";
  }
  Graph graph;
  const Status s = ReadG2o(path, &graph);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr(path + ":2: duplicate vertex id 0"));
  std::filesystem::remove(path);
}

TEST(G2oReaderTest, RealIntel) {
  const std::string path = SharedFile("intel_g2o/intel.g2o");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "absent: " << path;
  Graph graph;
  const Status s = ReadG2o(path, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.poses.size(), 1728u);
  EXPECT_EQ(graph.edges.size(), 2512u);
  EXPECT_TRUE(graph.landmarks.empty());
  for (const PoseVertex& pose : graph.poses) ASSERT_TRUE(pose.has_initial);
  // First edge: "EDGE_SE2 0 1 0.144012 -0.004462 -0.017453
  //              115.187 -9.86523 -7.085 347.418 185.36 224.616".
  const Edge& first = graph.edges[0];
  EXPECT_EQ(first.pose, 0);
  EXPECT_EQ(first.other, 1);
  EXPECT_EQ(first.information(0, 2), -7.085);
  EXPECT_EQ(first.information(2, 0), -7.085);
  EXPECT_EQ(first.information(1, 2), 185.36);
  EXPECT_EQ(first.information(2, 2), 224.616);
}

TEST(G2oReaderTest, RealManhattanHasNoVertices) {
  const std::string path = SharedFile("manhattan_g2o/manhattan.g2o");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "absent: " << path;
  Graph graph;
  const Status s = ReadG2o(path, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(graph.poses.size(), 3500u);
  EXPECT_EQ(graph.edges.size(), 5453u);
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    ASSERT_EQ(graph.poses[i].id, static_cast<PoseId>(i));
    ASSERT_FALSE(graph.poses[i].has_initial);
  }
}

TEST(G2oReaderTest, RealW100Toro) {
  const std::string path = SharedFile("w100/w100.graph");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "absent: " << path;
  Graph graph;
  G2oReadSummary summary;
  const Status s = ReadG2o(path, &graph, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(graph.poses.size(), 100u);
  EXPECT_EQ(graph.edges.size(), 300u);
  EXPECT_EQ(summary.equiv_ignored, 40);
  // "1 0 1 1 0 0" in TORO order is the identity.
  for (const Edge& edge : graph.edges) {
    ASSERT_EQ(edge.information, Eigen::Matrix3d::Identity());
  }
}

}  // namespace
}  // namespace splam
