#include "datasets/world.h"

#include <gtest/gtest.h>

#include <cmath>

#include "factors/angle.h"

namespace splam {
namespace {

TEST(WorldTest, BuiltinOfficeHasThesisStartAndSharedCorridorLines) {
  World w;
  ASSERT_TRUE(BuiltinWorld("office", &w).ok());
  EXPECT_NEAR(w.start(0), -5.7, 1e-12);
  EXPECT_NEAR(w.start(1), 3.9, 1e-12);
  EXPECT_NEAR(w.start(2), -kPi / 2, 1e-12);
  ASSERT_EQ(w.line_of_wall.size(), w.walls.size());
  // The four pieces of the north corridor wall (walls 4..7) are one line.
  EXPECT_EQ(w.line_of_wall[4], w.line_of_wall[5]);
  EXPECT_EQ(w.line_of_wall[4], w.line_of_wall[7]);
  EXPECT_NE(w.line_of_wall[4], w.line_of_wall[8]);  // south side differs
  const Eigen::Vector2d north = w.lines[w.line_of_wall[4]];
  EXPECT_NEAR(north(0), kPi / 2, 1e-12);
  EXPECT_NEAR(north(1), 1.0, 1e-12);
  EXPECT_FALSE(w.waypoints.empty());
}

TEST(WorldTest, BuiltinDividerStart) {
  World w;
  ASSERT_TRUE(BuiltinWorld("divider", &w).ok());
  EXPECT_EQ(w.start, Eigen::Vector3d(0, -3, 0));
  EXPECT_GT(w.bounds_max(0) - w.bounds_min(0), 16.0);
  World unknown;
  Status s = BuiltinWorld("castle", &unknown);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("office, divider"), std::string::npos);
}

TEST(WorldTest, WallLineIsNormalForm) {
  // Wall x = -3: the normal from the origin points to -x.
  Eigen::Vector2d l =
      WallLine({Eigen::Vector2d(-3, 1), Eigen::Vector2d(-3, 5)});
  EXPECT_NEAR(std::abs(l(0)), kPi, 1e-12);
  EXPECT_NEAR(l(1), 3.0, 1e-12);
  l = WallLine({Eigen::Vector2d(0, 2), Eigen::Vector2d(2, 0)});
  EXPECT_NEAR(l(0), kPi / 4, 1e-12);
  EXPECT_NEAR(l(1), std::sqrt(2.0), 1e-12);
}

TEST(WorldTest, ParsesOptionalRecords) {
  const char* text =
      "bounds 0 0 10 10  # box\n\nstart 1 1 0.5\nwall 0 0 10 0\n"
      "point 3 2 2\ntarget 7 5 5\nwaypoint 2 2\n";
  World w;
  ASSERT_TRUE(ParseWorld(text, "t", &w).ok());
  ASSERT_EQ(w.points.size(), 1u);
  EXPECT_EQ(w.points.at(3), Eigen::Vector2d(2, 2));
  EXPECT_EQ(w.targets.at(7), Eigen::Vector2d(5, 5));
  ASSERT_EQ(w.waypoints.size(), 1u);
}

struct BadWorld {
  const char* text;
  const char* expected;  // substring of the error
};

TEST(WorldTest, ErrorsNameTheLine) {
  const BadWorld cases[] = {
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwal 0 0 1 0\n",
       "w:3: unknown record 'wal'"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1\n",
       "w:3: truncated wall line"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1 0 7\n",
       "w:3: trailing garbage"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 nan 0\n",
       "w:3: wall field x2 is NaN"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 x 0\n",
       "w:3: wall field x2 is not a number"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 1 1 1 1\n",
       "w:3: wall has zero length"},
      {"bounds 1 0 0 1\n", "w:1: bounds need min_x < max_x"},
      {"bounds 0 0 1 1\nbounds 0 0 1 1\n", "w:2: second bounds line"},
      // A missing record names the last line of the input.
      {"bounds 0 0 1 1\nwall 0 0 1 0\n", "w:2: missing 'start' line"},
      {"start 0 0 0\nwall 0 0 1 0\n\n", "w:3: missing 'bounds' line"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\n", "w:2: no 'wall' lines"},
      {"", "w:1: missing 'bounds' line"},
      // |b - a|^2 overflows (was a NaN or a wrong line, fuzz bug 7).
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall -1e308 0 1e308 0\n",
       "w:3: wall is too long"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1e200 1e200\n",
       "w:3: wall is too long"},
      {"bounds 0 0 1 1\nstart 5 0.5 0\nwall 0 0 1 0\n",
       "w:2: start is outside"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1 0\nwaypoint 3 3\n",
       "w:4: waypoint is outside"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1 0\npoint 1 0 0\npoint 1 0 "
       "0\n",
       "w:5: duplicate point id 1"},
      {"bounds 0 0 1 1\nstart 0.5 0.5 0\nwall 0 0 1 0\npoint 1.5 0 0\n",
       "w:4: point field id is not an integer"},
  };
  for (const BadWorld& c : cases) {
    World w;
    w.name = "untouched";
    const Status s = ParseWorld(c.text, "w", &w);
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_NE(s.message().find(c.expected), std::string::npos)
        << "got: " << s.message() << "\nexpected: " << c.expected;
    EXPECT_EQ(w.name, "untouched");  // nothing written on error
  }
}

// Long walls that do not overflow keep a finite line through their ends.
TEST(WorldTest, VeryLongWallsHaveAFiniteLine) {
  World w;
  const Status s = ParseWorld(
      "bounds 0 0 1 1\nstart 0.5 0.5 0\nwall -1e150 1 1e150 1\n", "w", &w);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(w.lines.size(), 1u);
  EXPECT_NEAR(w.lines[0](0), kPi / 2, 1e-12);
  EXPECT_NEAR(w.lines[0](1), 1.0, 1e-12);
}

TEST(WorldTest, ReadWorldMissingFileNamesPath) {
  World w;
  const Status s = ReadWorld("/nonexistent/dir/w.world", &w);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/dir/w.world"), std::string::npos);
}

}  // namespace
}  // namespace splam
