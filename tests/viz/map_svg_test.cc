#include "viz/map_svg.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/viz/viz_test_util.h"

namespace splam {
namespace {

using testing_util::CountOf;
using testing_util::HaveTool;
using testing_util::IsWellFormedXml;
using testing_util::ReadFile;

constexpr double kPi = 3.14159265358979323846;

void AddPose(PoseId id, const Eigen::Vector3d& pose, Graph* graph,
             Estimate* estimate) {
  PoseVertex v;
  v.id = id;
  v.has_initial = true;
  v.initial = pose;
  graph->poses.push_back(v);
  estimate->poses[id] = pose;
}

void AddRelativePose(PoseId a, PoseId b, Graph* graph) {
  Edge e;
  e.kind = EdgeKind::kRelativePose;
  e.pose = a;
  e.other = b;
  graph->edges.push_back(e);
}

// A 10 m square driven counter-clockwise, 2.5 m between poses, closed by a
// loop closure from the last pose back to the first.
void SquareLoop(Graph* graph, Estimate* estimate) {
  graph->source = "square";
  for (int i = 0; i < 16; ++i) {
    const int side = i / 4;
    const double s = 2.5 * (i % 4);
    const Eigen::Vector2d corners[4] = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
    const Eigen::Vector2d dirs[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
    const Eigen::Vector2d xy = corners[side] + s * dirs[side];
    AddPose(i, {xy.x(), xy.y(), side * kPi / 2}, graph, estimate);
    if (i > 0) AddRelativePose(i - 1, i, graph);
  }
  AddRelativePose(15, 0, graph);
}

TEST(MapSvg, SquareLoopWritesAPolyline) {
  Graph graph;
  Estimate estimate;
  SquareLoop(&graph, &estimate);
  const std::string path = ::testing::TempDir() + "map_svg_square.svg";
  ASSERT_TRUE(WriteMapSvg(path, graph, nullptr, estimate, nullptr, {}).ok());
  const std::string svg = ReadFile(path);
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
  EXPECT_EQ(CountOf(svg, "<polyline"), 1u);
  EXPECT_NE(svg.find(">square</text>"), std::string::npos);  // default title
  EXPECT_NE(svg.find("loop closures (1)"), std::string::npos);
  EXPECT_NE(svg.find("16 poses, 1 loop closure<"), std::string::npos);
  EXPECT_NE(svg.find(">start</text>"), std::string::npos);
  EXPECT_NE(svg.find(">end</text>"), std::string::npos);
  EXPECT_NE(svg.find(">2 m</text>"), std::string::npos);  // 11 m wide view
  std::remove(path.c_str());
}

TEST(MapSvg, OptionsSelectEdges) {
  Graph graph;
  Estimate estimate;
  SquareLoop(&graph, &estimate);
  MapSvgOptions options;
  options.title = "edges";
  options.draw_loop_closures = false;
  options.draw_odometry_edges = true;
  std::string svg;
  ASSERT_TRUE(
      RenderMapSvg(graph, nullptr, estimate, nullptr, options, &svg).ok());
  EXPECT_NE(svg.find("odometry edges"), std::string::npos);
  EXPECT_EQ(svg.find("loop closures ("), std::string::npos);
  EXPECT_EQ(CountOf(svg, "<path d=\"M"), 2u);  // odometry + scale bar
  // The 15 odometry edges are one path.
  const size_t path = svg.find("<path d=\"M");
  EXPECT_EQ(CountOf(svg.substr(path, svg.find('>', path) - path), "M"), 15u);
}

TEST(MapSvg, InitialGuessIsFittedUnlessAbsurd) {
  Graph graph;
  Estimate estimate;
  SquareLoop(&graph, &estimate);
  std::string svg;

  Estimate near = estimate;  // 3x the estimate: in the view
  for (auto& [id, pose] : near.poses) pose.head<2>() *= 3.0;
  ASSERT_TRUE(RenderMapSvg(graph, &near, estimate, nullptr, {}, &svg).ok());
  EXPECT_NE(svg.find("initial guess"), std::string::npos);
  EXPECT_NE(svg.find(">5 m</text>"), std::string::npos);  // 33 m wide view
  EXPECT_EQ(CountOf(svg, "<polyline"), 2u);

  Estimate far = estimate;  // 100x: the view fits the estimate only
  for (auto& [id, pose] : far.poses) pose.head<2>() *= 100.0;
  ASSERT_TRUE(RenderMapSvg(graph, &far, estimate, nullptr, {}, &svg).ok());
  EXPECT_NE(svg.find(">2 m</text>"), std::string::npos);
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
}

TEST(MapSvg, LandmarksEllipsesAndGaps) {
  Graph graph;
  Estimate estimate;
  SquareLoop(&graph, &estimate);
  estimate.poses.erase(8);  // a missing pose breaks the trajectory
  LandmarkVertex point, line;
  point.id = 100;
  line.id = 101;
  line.kind = LandmarkKind::kLine;
  graph.landmarks = {point, line};
  estimate.landmarks[100] = {5, 5};
  estimate.landmarks[101] = {0.3, 4.0};  // (alpha, d): not drawn
  estimate.landmarks[102] = {12, 2};     // not in the graph: a point
  std::map<LandmarkId, Eigen::Matrix2d> covariances;
  covariances[100] = Eigen::Vector2d(0.04, 0.01).asDiagonal();
  covariances[102] = Eigen::Vector2d(1.0, -1.0).asDiagonal();  // not SPD
  std::string svg;
  ASSERT_TRUE(
      RenderMapSvg(graph, nullptr, estimate, &covariances, {}, &svg).ok());
  EXPECT_EQ(CountOf(svg, "<polyline"), 2u);
  EXPECT_NE(svg.find("landmarks (2)"), std::string::npos);
  EXPECT_NE(svg.find("3\xCF\x83 covariance"), std::string::npos);
  // One landmark ellipse plus the legend swatch.
  EXPECT_EQ(CountOf(svg, "<ellipse"), 2u);
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
}

TEST(MapSvg, EmptyInputsStillGiveAPicture) {
  std::string svg;
  ASSERT_TRUE(RenderMapSvg({}, nullptr, {}, nullptr, {}, &svg).ok());
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;

  Graph graph;  // no graph poses: the estimate's id order is used
  Estimate estimate;
  estimate.poses[1] = {0, 0, 0};
  estimate.poses[2] = {1, 0, 0};
  ASSERT_TRUE(RenderMapSvg(graph, nullptr, estimate, nullptr, {}, &svg).ok());
  EXPECT_EQ(CountOf(svg, "<polyline"), 1u);
}

TEST(MapSvg, ErrorsNameThePath) {
  Graph graph;
  Estimate estimate;
  SquareLoop(&graph, &estimate);
  const std::string bad = "/nonexistent-dir-splam/map.svg";
  Status status = WriteMapSvg(bad, graph, nullptr, estimate, nullptr, {});
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find(bad), std::string::npos) << status.message();

  MapSvgOptions options;
  options.width_px = 10;
  status = WriteMapSvg(::testing::TempDir() + "never.svg", graph, nullptr,
                       estimate, nullptr, options);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("width_px"), std::string::npos);
}

// A picture to look at: 50 poses around a 20 m circle, the drifted odometry
// as the initial guess, 5 landmarks with covariances, two loop closures.
// Written to $TEST_TMPDIR (default /tmp/) viz_demo.svg and rendered to
// viz_demo.png when rsvg-convert is installed.
TEST(MapSvg, DemoCircle) {
  Graph graph;
  graph.source = "demo";
  Estimate estimate, initial;
  constexpr int kPoses = 50;
  constexpr double kRadius = 20.0;
  for (int i = 0; i < kPoses; ++i) {
    const double t = 2.0 * kPi * i / kPoses;
    const Eigen::Vector3d pose(kRadius * std::sin(t),
                               kRadius * (1.0 - std::cos(t)), t);
    AddPose(i, pose, &graph, &estimate);
    // Odometry drift: a growing heading error rotates the initial guess.
    const double drift = 0.004 * i * i / kPoses;
    const Eigen::Vector2d d = pose.head<2>();
    initial.poses[i] = {
        std::cos(drift) * d.x() - std::sin(drift) * d.y(),
        std::sin(drift) * d.x() + std::cos(drift) * d.y() + 0.02 * i,
        t + drift};
    if (i > 0) AddRelativePose(i - 1, i, &graph);
  }
  AddRelativePose(kPoses - 1, 0, &graph);
  AddRelativePose(37, 2, &graph);
  std::map<LandmarkId, Eigen::Matrix2d> covariances;
  for (int k = 0; k < 5; ++k) {
    const double a = 2.0 * kPi * k / 5 + 0.3;
    const double r = k % 2 == 0 ? 12.0 : 27.0;
    LandmarkVertex v;
    v.id = 1000 + k;
    graph.landmarks.push_back(v);
    estimate.landmarks[v.id] = {r * std::cos(a), kRadius + r * std::sin(a)};
    initial.landmarks[v.id] = estimate.landmarks[v.id] + Eigen::Vector2d(1, 1);
    const double angle = a, s1 = 0.2 + 0.15 * k, s2 = 0.1 + 0.03 * k;
    Eigen::Matrix2d rotation;
    rotation << std::cos(angle), -std::sin(angle), std::sin(angle),
        std::cos(angle);
    covariances[v.id] = rotation *
                        Eigen::Vector2d(s1 * s1, s2 * s2).asDiagonal() *
                        rotation.transpose();
  }
  MapSvgOptions options;
  options.title = "Circle demo";
  const std::string svg_path = ::testing::TempDir() + "viz_demo.svg";
  ASSERT_TRUE(
      WriteMapSvg(svg_path, graph, &initial, estimate, &covariances, options)
          .ok());
  const std::string svg = ReadFile(svg_path);
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
  EXPECT_EQ(CountOf(svg, "<ellipse"), 6u);  // 5 landmarks + legend swatch
  EXPECT_NE(svg.find("loop closures (2)"), std::string::npos);

  if (!HaveTool("rsvg-convert")) GTEST_SKIP() << "rsvg-convert not installed";
  const std::string png_path = ::testing::TempDir() + "viz_demo.png";
  EXPECT_EQ(
      std::system(
          ("rsvg-convert -o '" + png_path + "' '" + svg_path + "'").c_str()),
      0);
  EXPECT_FALSE(ReadFile(png_path).empty());
}

}  // namespace
}  // namespace splam
