#include "datasets/g2o_writer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "datasets/g2o_reader.h"

namespace splam {
namespace {

using ::testing::HasSubstr;

Edge MakeEdge(EdgeKind kind, int64_t pose, int64_t other,
              const Eigen::Vector3d& z) {
  Edge edge;
  edge.kind = kind;
  edge.pose = pose;
  edge.other = other;
  edge.measurement = z;
  Eigen::Matrix3d information;
  information << 10.0 / 3.0, 0.1, -0.2, 0.1, 20, 1e-7, -0.2, 1e-7, 123456.789;
  if (MeasurementDim(kind) == 2) {
    edge.information.topLeftCorner<2, 2>() = information.topLeftCorner<2, 2>();
  } else if (MeasurementDim(kind) == 3) {
    edge.information = information;
  } else {
    edge.information(0, 0) = 4;
  }
  return edge;
}

// Every edge kind, awkward numbers, a line landmark that g2o cannot hold.
void MakeGraph(Graph* graph, Estimate* estimate) {
  graph->source = "made";
  for (PoseId id : {4, 2, 9}) {
    PoseVertex pose;
    pose.id = id;
    graph->poses.push_back(pose);
    estimate->poses[id] =
        Eigen::Vector3d(1.0 / 3.0 + id, -1e-310, 3.0 - 0.1 * id);
  }
  for (LandmarkId id : {20, 21}) {
    LandmarkVertex landmark;
    landmark.id = id;
    landmark.kind = id == 21 ? LandmarkKind::kLine : LandmarkKind::kPoint;
    graph->landmarks.push_back(landmark);
    estimate->landmarks[id] = Eigen::Vector2d(std::sqrt(2.0) * id, -0.0);
  }
  graph->fixed_poses = {4};
  graph->edges.push_back(MakeEdge(EdgeKind::kRelativePose, 4, 2,
                                  Eigen::Vector3d(0.1, 1e10, -3.0)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kRangeBearing, 2, 20, Eigen::Vector3d(5, 0.5, 0)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kPoint, 2, 20, Eigen::Vector3d(1.0 / 7.0, 2, 0)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kLine, 9, 21, Eigen::Vector3d(0.3, 4, 0)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kBearing, 9, 20, Eigen::Vector3d(0.7, 0, 0)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kPosePrior, 9, 0, Eigen::Vector3d(-1, -2, 3.14159)));
  graph->edges.push_back(
      MakeEdge(EdgeKind::kRelativePose, 2, 9, Eigen::Vector3d(1e-17, 0, 1)));
}

// The graph that ReadG2o should give back: written edges and point landmarks
// only, with the estimate as initial values.
void ExpectSameGraph(const Graph& written, const Estimate& estimate,
                     const Graph& read) {
  ASSERT_EQ(read.poses.size(), written.poses.size());
  for (size_t i = 0; i < written.poses.size(); ++i) {
    EXPECT_EQ(read.poses[i].id, written.poses[i].id);
    EXPECT_TRUE(read.poses[i].has_initial);
    EXPECT_EQ(read.poses[i].initial, estimate.poses.at(written.poses[i].id));
  }
  std::vector<const LandmarkVertex*> points;
  for (const LandmarkVertex& landmark : written.landmarks) {
    if (landmark.kind == LandmarkKind::kPoint) points.push_back(&landmark);
  }
  ASSERT_EQ(read.landmarks.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(read.landmarks[i].id, points[i]->id);
    EXPECT_EQ(read.landmarks[i].initial, estimate.landmarks.at(points[i]->id));
  }
  std::vector<const Edge*> edges;
  for (const Edge& edge : written.edges) {
    if (edge.kind == EdgeKind::kRelativePose ||
        edge.kind == EdgeKind::kPosePrior || edge.kind == EdgeKind::kPoint) {
      edges.push_back(&edge);
    }
  }
  ASSERT_EQ(read.edges.size(), edges.size());
  for (size_t i = 0; i < edges.size(); ++i) {
    SCOPED_TRACE("edge " + std::to_string(i));
    const Edge& a = *edges[i];
    const Edge& b = read.edges[i];
    const int n = MeasurementDim(a.kind);
    EXPECT_EQ(b.kind, a.kind);
    EXPECT_EQ(b.pose, a.pose);
    if (a.kind != EdgeKind::kPosePrior) {
      EXPECT_EQ(b.other, a.other);
    }
    EXPECT_EQ(b.measurement.head(n), a.measurement.head(n));
    EXPECT_EQ(b.information.topLeftCorner(n, n),
              a.information.topLeftCorner(n, n));
  }
  EXPECT_EQ(read.fixed_poses, written.fixed_poses);
}

TEST(G2oWriterTest, RoundTripIsExact) {
  Graph graph;
  Estimate estimate;
  MakeGraph(&graph, &estimate);
  std::ostringstream out;
  G2oWriteSummary summary;
  Status s = WriteG2o(out, "out.g2o", graph, estimate, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.edges_skipped, 3);
  EXPECT_EQ(summary.landmarks_skipped, 1);
  EXPECT_THAT(out.str(),
              HasSubstr("# not written (no g2o 2D tag): 3 range-bearing/"
                        "bearing/line edges, 1 line landmarks"));

  std::istringstream in(out.str());
  Graph read;
  s = ParseG2o(in, "out.g2o", &read);
  ASSERT_TRUE(s.ok()) << s.message() << "\n" << out.str();
  ExpectSameGraph(graph, estimate, read);
}

TEST(G2oWriterTest, WritesTheDocumentedLines) {
  Graph graph;
  PoseVertex pose;
  pose.id = 0;
  graph.poses.push_back(pose);
  pose.id = 1;
  graph.poses.push_back(pose);
  Edge edge;
  edge.pose = 0;
  edge.other = 1;
  edge.measurement = Eigen::Vector3d(1, 2, 0.5);
  edge.information << 1, 2, 3, 2, 5, 6, 3, 6, 10;
  graph.edges.push_back(edge);
  Estimate estimate;
  estimate.poses[0] = Eigen::Vector3d(0, 0, 0);
  estimate.poses[1] = Eigen::Vector3d(0.1, 0, 0);
  std::ostringstream out;
  ASSERT_TRUE(WriteG2o(out, "x", graph, estimate).ok());
  EXPECT_THAT(out.str(), HasSubstr("VERTEX_SE2 0 0 0 0\n"));
  EXPECT_THAT(out.str(), HasSubstr("VERTEX_SE2 1 0.10000000000000001 0 0\n"));
  EXPECT_THAT(out.str(), HasSubstr("EDGE_SE2 0 1 1 2 0.5 1 2 3 5 6 10\n"));
}

TEST(G2oWriterTest, RoundTripThroughAFile) {
  Graph graph;
  Estimate estimate;
  MakeGraph(&graph, &estimate);
  const std::string path = ::testing::TempDir() + "/g2o_writer_test.g2o";
  Status s = WriteG2o(path, graph, estimate);
  ASSERT_TRUE(s.ok()) << s.message();
  Graph read;
  s = ReadG2o(path, &read);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSameGraph(graph, estimate, read);
  std::filesystem::remove(path);
}

TEST(G2oWriterTest, UnwritablePathIsAnError) {
  Graph graph;
  Estimate estimate;
  MakeGraph(&graph, &estimate);
  Status s = WriteG2o("/nonexistent/dir/out.g2o", graph, estimate);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(),
              HasSubstr("cannot open '/nonexistent/dir/out.g2o' for writing"));
  s = WriteG2o(::testing::TempDir(), graph, estimate);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("is a directory"));
}

TEST(G2oWriterTest, BadInputsAreErrorsAndWriteNothing) {
  const std::string path = ::testing::TempDir() + "/g2o_writer_test_bad.g2o";
  std::filesystem::remove(path);
  {
    Graph graph;
    Estimate estimate;
    MakeGraph(&graph, &estimate);
    estimate.poses.erase(9);
    const Status s = WriteG2o(path, graph, estimate);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr("the estimate has no value for pose 9"));
    EXPECT_FALSE(std::filesystem::exists(path));
  }
  {
    Graph graph;
    Estimate estimate;
    MakeGraph(&graph, &estimate);
    estimate.landmarks[20](0) = std::nan("");
    const Status s = WriteG2o(path, graph, estimate);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr("landmark 20 is not finite"));
  }
  {
    Graph graph;
    Estimate estimate;
    MakeGraph(&graph, &estimate);
    graph.landmarks[0].id = 2;  // also a pose id
    estimate.landmarks[2] = Eigen::Vector2d(1, 1);
    std::ostringstream out;
    const Status s = WriteG2o(out, "x", graph, estimate);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr("id 2 is both a pose and a point"));
    EXPECT_TRUE(out.str().empty());
  }
  {
    Graph graph;
    Estimate estimate;
    MakeGraph(&graph, &estimate);
    graph.edges[0].other = 77;
    std::ostringstream out;
    const Status s = WriteG2o(out, "x", graph, estimate);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(),
                HasSubstr("edge #0 names pose 77, which is not in the graph"));
  }
}

TEST(G2oWriterTest, RealIntelRoundTrip) {
  const std::string path =
      std::string(SPLAM_SHARED_DATASETS_DIR) + "/intel_g2o/intel.g2o";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "absent: " << path;
  Graph graph;
  Status s = ReadG2o(path, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  Estimate estimate;
  for (const PoseVertex& pose : graph.poses) {
    estimate.poses[pose.id] = pose.initial;
  }
  std::ostringstream out;
  s = WriteG2o(out, "intel-out", graph, estimate);
  ASSERT_TRUE(s.ok()) << s.message();
  std::istringstream in(out.str());
  Graph read;
  s = ParseG2o(in, "intel-out", &read);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectSameGraph(graph, estimate, read);
}

}  // namespace
}  // namespace splam
