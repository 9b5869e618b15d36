#include "datasets/initial_guess.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "datasets/g2o_reader.h"
#include "datasets/victoria_park_reader.h"
#include "factors/angle.h"

namespace splam {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Values below are composed by hand, independently of factors/se2.h.
constexpr double kTol = 1e-12;

void AddPoses(Graph* graph, std::initializer_list<PoseId> ids) {
  for (PoseId id : ids) {
    PoseVertex pose;
    pose.id = id;
    graph->poses.push_back(pose);
  }
}

void AddOdometry(Graph* graph, PoseId a, PoseId b, double dx, double dy,
                 double dth) {
  Edge edge;
  edge.kind = EdgeKind::kRelativePose;
  edge.pose = a;
  edge.other = b;
  edge.measurement = Eigen::Vector3d(dx, dy, dth);
  graph->edges.push_back(edge);
}

void AddObservation(Graph* graph, EdgeKind kind, PoseId pose, LandmarkId id,
                    double z0, double z1) {
  Edge edge;
  edge.kind = kind;
  edge.pose = pose;
  edge.other = id;
  edge.measurement = Eigen::Vector3d(z0, z1, 0.0);
  graph->edges.push_back(edge);
}

void ExpectPose(const PoseVertex& pose, double x, double y, double theta) {
  SCOPED_TRACE("pose " + std::to_string(pose.id));
  EXPECT_TRUE(pose.has_initial);
  EXPECT_NEAR(pose.initial(0), x, kTol);
  EXPECT_NEAR(pose.initial(1), y, kTol);
  EXPECT_NEAR(WrapAngle(pose.initial(2) - theta), 0.0, kTol);
}

TEST(InitialGuessTest, ComposesAChainFromTheOrigin) {
  Graph graph;
  AddPoses(&graph, {0, 1, 2});
  AddOdometry(&graph, 0, 1, 1, 0, kPi / 2);
  AddOdometry(&graph, 1, 2, 1, 0, 0);
  InitialGuessReport report;
  const Status s = CompleteInitialGuess(&graph, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectPose(graph.poses[0], 0, 0, 0);
  ExpectPose(graph.poses[1], 1, 0, kPi / 2);
  ExpectPose(graph.poses[2], 1, 1, kPi / 2);
  EXPECT_EQ(report.components, 1);
  EXPECT_EQ(report.poses_composed, 2);
  EXPECT_EQ(report.components_from_origin, 1);
  EXPECT_THAT(report.component_roots, ElementsAre(0));
}

TEST(InitialGuessTest, UsesEdgesBackwards) {
  Graph graph;
  AddPoses(&graph, {0, 1});
  // T_1_0 = (1, 0, pi/2): pose 0 seen from pose 1. So T_0_1 = (0, 1, -pi/2).
  AddOdometry(&graph, 1, 0, 1, 0, kPi / 2);
  const Status s = CompleteInitialGuess(&graph, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectPose(graph.poses[0], 0, 0, 0);
  ExpectPose(graph.poses[1], 0, 1, -kPi / 2);
}

TEST(InitialGuessTest, BrokenChainGivesTwoComponents) {
  Graph graph;
  AddPoses(&graph, {0, 1, 2, 3});
  AddOdometry(&graph, 0, 1, 1, 0, 0);
  AddOdometry(&graph, 2, 3, 2, 0, 0);
  InitialGuessReport report;
  const Status s = CompleteInitialGuess(&graph, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.components, 2);
  EXPECT_EQ(report.components_from_origin, 2);
  EXPECT_EQ(report.poses_composed, 2);
  EXPECT_THAT(report.component_roots, ElementsAre(0, 2));
  ExpectPose(graph.poses[1], 1, 0, 0);
  ExpectPose(graph.poses[2], 0, 0, 0);
  ExpectPose(graph.poses[3], 2, 0, 0);
}

TEST(InitialGuessTest, IsolatedPoseIsItsOwnComponent) {
  Graph graph;
  AddPoses(&graph, {0, 1, 7});
  AddOdometry(&graph, 0, 1, 1, 0, 0);
  InitialGuessReport report;
  ASSERT_TRUE(CompleteInitialGuess(&graph, &report).ok());
  EXPECT_EQ(report.components, 2);
  EXPECT_THAT(report.component_roots, ElementsAre(0, 7));
  ExpectPose(graph.poses[2], 0, 0, 0);
}

TEST(InitialGuessTest, KeepsVertexValuesAndStartsFromThem) {
  Graph graph;
  AddPoses(&graph, {0, 1, 2});
  graph.poses[1].has_initial = true;
  graph.poses[1].initial = Eigen::Vector3d(5, 5, kPi / 2);
  AddOdometry(&graph, 0, 1, 1, 0, 0);
  AddOdometry(&graph, 1, 2, 1, 0, 0);
  InitialGuessReport report;
  ASSERT_TRUE(CompleteInitialGuess(&graph, &report).ok());
  ExpectPose(graph.poses[1], 5, 5, kPi / 2);
  // T_w_0 = T_w_1 * T_0_1^-1, T_0_1^-1 = (-1, 0, 0).
  ExpectPose(graph.poses[0], 5, 4, kPi / 2);
  ExpectPose(graph.poses[2], 5, 6, kPi / 2);
  EXPECT_EQ(report.components, 1);
  EXPECT_EQ(report.components_from_origin, 0);
  EXPECT_EQ(report.poses_composed, 2);
}

TEST(InitialGuessTest, AllValuesPresentChangesNothing) {
  Graph graph;
  AddPoses(&graph, {0, 1});
  for (PoseVertex& pose : graph.poses) {
    pose.has_initial = true;
    pose.initial = Eigen::Vector3d(pose.id * 10.0, 3, 0.5);
  }
  AddOdometry(&graph, 0, 1, 1, 0, 0);  // inconsistent on purpose
  InitialGuessReport report;
  ASSERT_TRUE(CompleteInitialGuess(&graph, &report).ok());
  EXPECT_EQ(graph.poses[1].initial, Eigen::Vector3d(10, 3, 0.5));
  EXPECT_EQ(report.poses_composed, 0);
}

TEST(InitialGuessTest, PrefersTheEarliestEdgeOverALoopClosure) {
  Graph graph;
  AddPoses(&graph, {0, 1, 2});
  AddOdometry(&graph, 0, 1, 1, 0, 0);
  AddOdometry(&graph, 1, 2, 1, 0, 0);
  AddOdometry(&graph, 0, 2, 5, 0, 0);  // a (bad) loop closure, later in file
  ASSERT_TRUE(CompleteInitialGuess(&graph, nullptr).ok());
  ExpectPose(graph.poses[2], 2, 0, 0);
}

TEST(InitialGuessTest, PriorSeedsAPose) {
  Graph graph;
  AddPoses(&graph, {0, 1});
  AddOdometry(&graph, 0, 1, 1, 0, 0);
  Edge prior;
  prior.kind = EdgeKind::kPosePrior;
  prior.pose = 1;
  prior.measurement = Eigen::Vector3d(3, 4, 0);
  graph.edges.push_back(prior);
  InitialGuessReport report;
  ASSERT_TRUE(CompleteInitialGuess(&graph, &report).ok());
  EXPECT_EQ(report.poses_from_prior, 1);
  EXPECT_EQ(report.components_from_origin, 0);
  ExpectPose(graph.poses[1], 3, 4, 0);
  ExpectPose(graph.poses[0], 2, 4, 0);
}

TEST(InitialGuessTest, LandmarksFromTheirFirstObservation) {
  Graph graph;
  AddPoses(&graph, {0});
  graph.poses[0].has_initial = true;
  graph.poses[0].initial = Eigen::Vector3d(1, 2, kPi / 2);
  for (LandmarkId id : {10, 11, 12, 13, 14}) {
    LandmarkVertex landmark;
    landmark.id = id;
    landmark.kind = id == 12 ? LandmarkKind::kLine : LandmarkKind::kPoint;
    graph.landmarks.push_back(landmark);
  }
  graph.landmarks[4].has_initial = true;
  graph.landmarks[4].initial = Eigen::Vector2d(-7, -8);
  // Robot at (1, 2) facing +y: robot x is world +y, robot y is world -x.
  AddObservation(&graph, EdgeKind::kPoint, 0, 10, 3, 1);
  AddObservation(&graph, EdgeKind::kPoint, 0, 10, 100, 100);  // not first
  AddObservation(&graph, EdgeKind::kRangeBearing, 0, 11, 2, kPi / 2);
  // Robot-frame line alpha = 0, d = 3: the world line y = 5 (alpha pi/2).
  AddObservation(&graph, EdgeKind::kLine, 0, 12, 0, 3);
  Edge bearing;
  bearing.kind = EdgeKind::kBearing;
  bearing.pose = 0;
  bearing.other = 13;
  bearing.measurement = Eigen::Vector3d(kPi / 2, 0, 0);
  graph.edges.push_back(bearing);
  AddObservation(&graph, EdgeKind::kPoint, 0, 14, 1, 1);

  InitialGuessReport report;
  const Status s = CompleteInitialGuess(&graph, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.landmarks_initialised, 4);
  EXPECT_EQ(report.landmarks_from_bearing, 1);
  for (const LandmarkVertex& landmark : graph.landmarks) {
    EXPECT_TRUE(landmark.has_initial);
  }
  EXPECT_TRUE(graph.landmarks[0].initial.isApprox(Eigen::Vector2d(0, 5)));
  EXPECT_TRUE(graph.landmarks[1].initial.isApprox(Eigen::Vector2d(-1, 2)));
  EXPECT_NEAR(graph.landmarks[2].initial(0), kPi / 2, kTol);
  EXPECT_NEAR(graph.landmarks[2].initial(1), 5, kTol);
  EXPECT_TRUE(graph.landmarks[3].initial.isApprox(Eigen::Vector2d(0, 2)));
  EXPECT_EQ(graph.landmarks[4].initial, Eigen::Vector2d(-7, -8));
}

TEST(InitialGuessTest, ErrorsLeaveTheGraphUntouched) {
  {
    Graph graph;
    graph.source = "g";
    AddPoses(&graph, {0, 1});
    AddOdometry(&graph, 0, 1, 1, 0, 0);
    AddOdometry(&graph, 1, 5, 1, 0, 0);
    graph.edges.back().source_line = 9;
    const Status s = CompleteInitialGuess(&graph, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr("g:9: edge to unknown pose id 5"));
    EXPECT_FALSE(graph.poses[1].has_initial);
  }
  {
    Graph graph;
    AddPoses(&graph, {0});
    LandmarkVertex landmark;
    landmark.id = 3;
    graph.landmarks.push_back(landmark);
    const Status s = CompleteInitialGuess(&graph, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(
        s.message(),
        HasSubstr("landmark 3 has no initial value and no observation"));
    EXPECT_FALSE(graph.poses[0].has_initial);
  }
  {
    Graph graph;
    AddPoses(&graph, {0});
    AddObservation(&graph, EdgeKind::kPoint, 0, 4, 1, 1);
    const Status s = CompleteInitialGuess(&graph, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(), HasSubstr("edge to unknown landmark id 4"));
  }
  {
    Graph graph;
    AddPoses(&graph, {0});
    LandmarkVertex line;
    line.id = 4;
    line.kind = LandmarkKind::kLine;
    graph.landmarks.push_back(line);
    AddObservation(&graph, EdgeKind::kRangeBearing, 0, 4, 1, 1);
    const Status s = CompleteInitialGuess(&graph, nullptr);
    ASSERT_FALSE(s.ok());
    EXPECT_THAT(s.message(),
                HasSubstr("point observation of landmark 4, which is a line"));
  }
}

TEST(InitialGuessTest, Deterministic) {
  Graph a;
  AddPoses(&a, {3, 1, 2, 0});
  AddOdometry(&a, 3, 1, 1, 0.1, 0.2);
  AddOdometry(&a, 2, 0, 1, -0.1, 0.3);
  AddOdometry(&a, 1, 2, 0.5, 0.5, -0.2);
  AddOdometry(&a, 3, 0, 2, 2, 2);
  Graph b = a;
  ASSERT_TRUE(CompleteInitialGuess(&a, nullptr).ok());
  ASSERT_TRUE(CompleteInitialGuess(&b, nullptr).ok());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].initial, b.poses[i].initial);
  }
  // Pose 3 (first in order) at the origin; 3-1 then 1-2 then 2-0 (earliest
  // edges first), not the direct 3-0 edge.
  ExpectPose(a.poses[0], 0, 0, 0);
  EXPECT_TRUE(a.poses[1].initial.isApprox(Eigen::Vector3d(1, 0.1, 0.2)));
  EXPECT_GT((a.poses[3].initial.head<2>() - Eigen::Vector2d(2, 2)).norm(), 0.1);
}

TEST(InitialGuessTest, BundledVictoriaPark) {
  Graph graph;
  Status s = ReadVictoriaPark(std::string(SPLAM_SOURCE_DIR) +
                                  "/datasets/victoria_park/victoria_park.txt",
                              &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  InitialGuessReport report;
  s = CompleteInitialGuess(&graph, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.components, 1);
  EXPECT_EQ(report.poses_composed, 6968);
  EXPECT_EQ(report.landmarks_initialised, 151);
  for (const PoseVertex& pose : graph.poses) {
    ASSERT_TRUE(pose.has_initial);
    ASSERT_TRUE(pose.initial.allFinite());
  }
}

TEST(InitialGuessTest, RealManhattan) {
  const std::string path =
      std::string(SPLAM_SHARED_DATASETS_DIR) + "/manhattan_g2o/manhattan.g2o";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "absent: " << path;
  Graph graph;
  Status s = ReadG2o(path, &graph);
  ASSERT_TRUE(s.ok()) << s.message();
  InitialGuessReport report;
  s = CompleteInitialGuess(&graph, &report);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(report.components, 1);
  EXPECT_EQ(report.poses_composed, 3499);
  EXPECT_EQ(report.components_from_origin, 1);
}

}  // namespace
}  // namespace splam
