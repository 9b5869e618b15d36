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

}  // namespace
}  // namespace splam
