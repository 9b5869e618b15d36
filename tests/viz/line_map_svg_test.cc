#include "viz/line_map_svg.h"

#include <gtest/gtest.h>

#include "tests/viz/viz_test_util.h"

namespace splam {
namespace {

TEST(LineMapSvgTest, DrawsEveryLayerAsWellFormedSvg) {
  LineMapPicture p;
  p.title = "a <world> & more";
  p.true_walls = {{Eigen::Vector2d(0, 0), Eigen::Vector2d(10, 0)},
                  {Eigen::Vector2d(10, 0), Eigen::Vector2d(10, 5)}};
  p.map_segments = {{Eigen::Vector2d(0.1, 0.05), Eigen::Vector2d(9, 0.05)}};
  p.trajectory = {Eigen::Vector2d(1, 1), Eigen::Vector2d(2, 1),
                  Eigen::Vector2d(3, 2)};
  p.scan_points = {Eigen::Vector2d(5, 0), Eigen::Vector2d(6, 0)};
  p.has_start = true;
  p.start = Eigen::Vector3d(1, 1, 0.5);
  const std::string svg = RenderLineMapSvg(p);
  std::string error;
  ASSERT_TRUE(testing_util::IsWellFormedXml(svg, &error)) << error;
  EXPECT_NE(svg.find("a &lt;world&gt; &amp; more"), std::string::npos);
  EXPECT_NE(svg.find("walls (truth)"), std::string::npos);
  EXPECT_NE(svg.find("line segments (map)"), std::string::npos);
  EXPECT_NE(svg.find("last scan"), std::string::npos);
  EXPECT_EQ(svg.find("reference trajectory"), std::string::npos);  // not given
  EXPECT_EQ(svg.find("rejected by the robust loss"), std::string::npos);
  p.rejected_segments = {{Eigen::Vector2d(2, 3), Eigen::Vector2d(4, 3)}};
  const std::string with_rejected = RenderLineMapSvg(p);
  ASSERT_TRUE(testing_util::IsWellFormedXml(with_rejected, &error)) << error;
  EXPECT_NE(with_rejected.find("line segments rejected by the robust loss"),
            std::string::npos);
  EXPECT_EQ(testing_util::CountOf(with_rejected, "#f2a0a0"),
            testing_util::CountOf(svg, "#f2a0a0") + 2);  // segment + legend
  EXPECT_GE(testing_util::CountOf(svg, "<circle"),
            3u);  // 2 scan points + start
  // The first and last scans' returns: one dot each plus a legend entry.
  EXPECT_EQ(svg.find("first "), std::string::npos);
  p.first_scan_points = {Eigen::Vector2d(5, 0.1), Eigen::Vector2d(6, 0.1),
                         Eigen::Vector2d(7, 0.1)};
  p.last_scan_points = {Eigen::Vector2d(5, 0.2), Eigen::Vector2d(6, 0.2)};
  p.end_scans = 20;
  const std::string with_ends = RenderLineMapSvg(p);
  ASSERT_TRUE(testing_util::IsWellFormedXml(with_ends, &error)) << error;
  EXPECT_NE(with_ends.find("first 20 scans"), std::string::npos);
  EXPECT_NE(with_ends.find("last 20 scans"), std::string::npos);
  EXPECT_EQ(testing_util::CountOf(with_ends, "#ff7f0e"), 3u + 1u);
  EXPECT_EQ(testing_util::CountOf(with_ends, "#8c564b"), 2u + 1u);
}

TEST(LineMapSvgTest, WriteReportsTheBadPath) {
  const Status s = WriteLineMapSvg("/nonexistent/dir/x.svg", LineMapPicture());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/dir/x.svg"), std::string::npos);
}

}  // namespace
}  // namespace splam
