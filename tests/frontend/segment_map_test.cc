#include "frontend/segment_map.h"

#include <gtest/gtest.h>

#include <cmath>

namespace splam {
namespace {

const Eigen::Vector2d kLineY2(M_PI / 2, 2.0);  // y = 2

TEST(SegmentMapTest, OverlappingSegmentsMerge) {
  SegmentMap map(0.05);
  map.Add(1, kLineY2, Eigen::Vector2d(0, 2.01), Eigen::Vector2d(3, 1.99));
  map.Add(1, kLineY2, Eigen::Vector2d(2, 2), Eigen::Vector2d(5, 2));
  ASSERT_EQ(map.Segments(1)->size(), 1u);
  EXPECT_NEAR(map.Length(1), 5.0, 1e-12);
  // Projected onto the line (eq. 5.4).
  EXPECT_NEAR(map.Segments(1)->front().a(1), 2.0, 1e-12);
}

TEST(SegmentMapTest, DisjointSegmentsStaySeparateUntilBridged) {
  SegmentMap map(0.05);
  map.Add(1, kLineY2, Eigen::Vector2d(0, 2), Eigen::Vector2d(1, 2));
  map.Add(1, kLineY2, Eigen::Vector2d(2, 2), Eigen::Vector2d(3, 2));
  map.Add(1, kLineY2, Eigen::Vector2d(4, 2), Eigen::Vector2d(5, 2));
  EXPECT_EQ(map.Segments(1)->size(), 3u);
  EXPECT_EQ(map.num_segments(), 3);
  // One segment overlapping all three merges them into one (text after 5.3).
  map.Add(1, kLineY2, Eigen::Vector2d(5.5, 2), Eigen::Vector2d(0.5, 2));
  ASSERT_EQ(map.Segments(1)->size(), 1u);
  EXPECT_NEAR(map.Length(1), 5.5, 1e-12);
  // Other features are untouched.
  map.Add(2, Eigen::Vector2d(0, 1), Eigen::Vector2d(1, 0),
          Eigen::Vector2d(1, 1));
  EXPECT_EQ(map.Segments(1)->size(), 1u);
  EXPECT_EQ(map.num_segments(), 2);
}

TEST(SegmentMapTest, GapBelowToleranceMerges) {
  SegmentMap map(0.1);
  map.Add(1, kLineY2, Eigen::Vector2d(0, 2), Eigen::Vector2d(1, 2));
  map.Add(1, kLineY2, Eigen::Vector2d(1.08, 2), Eigen::Vector2d(2, 2));
  EXPECT_EQ(map.Segments(1)->size(), 1u);
  map.Add(1, kLineY2, Eigen::Vector2d(2.2, 2), Eigen::Vector2d(3, 2));
  EXPECT_EQ(map.Segments(1)->size(), 2u);
}

TEST(SegmentMapTest, ReprojectMovesEndPointsOntoTheNewLine) {
  SegmentMap map;
  map.Add(3, kLineY2, Eigen::Vector2d(0, 2), Eigen::Vector2d(4, 2));
  const Eigen::Vector2d new_line(M_PI / 2 + 0.05, 2.1);
  map.Reproject(3, new_line);
  const Eigen::Vector2d n(std::cos(new_line(0)), std::sin(new_line(0)));
  for (const Segment2& s : *map.Segments(3)) {
    EXPECT_NEAR(n.dot(s.a), 2.1, 1e-12);
    EXPECT_NEAR(n.dot(s.b), 2.1, 1e-12);
  }
  // Eq. 5.4 moves along the normal: the along-line coordinate is kept.
  const Segment2 s = map.Segments(3)->front();
  const Eigen::Vector2d expected =
      Eigen::Vector2d(0, 2) + (2.1 - n.dot(Eigen::Vector2d(0, 2))) * n;
  EXPECT_LT(std::min((s.a - expected).norm(), (s.b - expected).norm()), 1e-12);
  map.Reproject(99, new_line);  // unknown id: no-op
  EXPECT_EQ(map.Segments(99), nullptr);
  map.Remove(3);
  EXPECT_EQ(map.Segments(3), nullptr);
  EXPECT_EQ(map.num_segments(), 0);
}

// The line (alpha, d >= 0) through p with direction angle phi.
Eigen::Vector2d LineAt(const Eigen::Vector2d& p, double phi) {
  Eigen::Vector2d n(-std::sin(phi), std::cos(phi));
  if (n.dot(p) < 0) n = -n;
  return Eigen::Vector2d(std::atan2(n(1), n(0)), n.dot(p));
}

// Two features of one wall a few degrees apart cross; a corner where one
// wall overshoots the other by a few cm, a parallel wall and a crossing
// within the margin of an end point do not count.
TEST(SegmentMapTest, CountCrossingsCountsOnlyInteriorCrossings) {
  SegmentMap map(0.05);
  map.Add(1, LineAt({0, 1}, 0), {0, 1}, {4, 1});  // y = 1, x in [0, 4]
  EXPECT_EQ(CountCrossings(map), 0);
  map.Add(3, LineAt({4, 0}, M_PI / 2), {4, 0}, {4, 1.05});  // corner
  map.Add(4, LineAt({0, 1.2}, 0), {0, 1.2}, {4, 1.2});      // parallel
  EXPECT_EQ(CountCrossings(map), 0);
  const double phi = 3.0 * M_PI / 180.0;
  const Eigen::Vector2d dir(std::cos(phi), std::sin(phi)), at(2, 1);
  map.Add(2, LineAt(at, phi), at - 1.5 * dir, at + 1.5 * dir);
  EXPECT_EQ(CountCrossings(map), 1) << "3 deg apart across y = 1";
  // A crossing 0.05 m inside an end point of feature 1 is within the margin.
  map.Add(5, LineAt({3.95, 1}, 1.2),
          Eigen::Vector2d(3.95, 1) -
              0.5 * Eigen::Vector2d(std::cos(1.2), std::sin(1.2)),
          Eigen::Vector2d(3.95, 1) +
              0.5 * Eigen::Vector2d(std::cos(1.2), std::sin(1.2)));
  EXPECT_EQ(CountCrossings(map, 0.1), 1);
  EXPECT_EQ(CountCrossings(map, 0.01), 2);
}

}  // namespace
}  // namespace splam
