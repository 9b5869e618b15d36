#include "viz/svg.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "tests/viz/viz_test_util.h"

namespace splam {
namespace {

using testing_util::CountOf;
using testing_util::HaveTool;
using testing_util::IsWellFormedXml;
using testing_util::ReadFile;

constexpr double kPi = 3.14159265358979323846;

// Value of the first `name="..."` attribute after `from` in `svg`.
double Attribute(const std::string& svg, const std::string& name,
                 size_t from = 0) {
  const std::string key = " " + name + "=\"";
  const size_t p = svg.find(key, from);
  if (p == std::string::npos) return std::nan("");
  return std::strtod(svg.c_str() + p + key.size(), nullptr);
}

// Every maximal run of digits and dots (with a leading minus) in `text`
// (pass the document after its header: "w3.org" would count).
std::vector<std::string> Numbers(const std::string& text) {
  std::vector<std::string> numbers;
  for (size_t i = 0; i < text.size();) {
    if (!std::isdigit(static_cast<unsigned char>(text[i]))) {
      ++i;
      continue;
    }
    size_t j = i;
    while (
        j < text.size() &&
        (std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '.'))
      ++j;
    const bool minus = i > 0 && text[i - 1] == '-';
    numbers.push_back(text.substr(i - minus, j - i + minus));
    i = j;
  }
  return numbers;
}

SvgCanvas CanvasWithEverything() {
  SvgCanvas canvas(-5, -2, 15, 8, 800);
  canvas.Polyline({{0, 0}, {5, 1}, {10, 0}, {12, 5}}, "#1f77b4", 2.0);
  canvas.Polyline({{0, 1}, {6, 2}}, "#999", 1.0, 0.5, /*dashed=*/true);
  canvas.Segment({0, 0}, {10, 5}, "red", 1.0, 0.3);
  canvas.Segments({{{1, 1}, {2, 2}}, {{3, 3}, {4, 1}}}, "green", 1.0);
  canvas.Circle({3, 3}, 4.0, "orange");
  canvas.CovarianceEllipse({3, 3}, Eigen::Vector2d(0.5, 0.2).asDiagonal(), 3.0,
                           "#e6550d", 1.0, 1.0, "#e6550d", 0.2);
  canvas.TextAtWorld({1, 1}, "a<b & \"c\" 'd'", 12.0);
  canvas.TextAtPixel({10, 10}, "pixel > text", 10.0, "#000",
                     TextAnchor::kMiddle);
  canvas.SetTitle("Title & <stuff>", "subtitle");
  canvas.SetLegend({{"#1f77b4", "line", LegendSymbol::kLine},
                    {"#999", "dashed", LegendSymbol::kDashedLine},
                    {"orange", "dot", LegendSymbol::kDot},
                    {"#e6550d", "ellipse", LegendSymbol::kEllipse}});
  canvas.EnableScaleBar();
  return canvas;
}

TEST(SvgCanvas, OutputIsWellFormedXml) {
  const std::string svg = CanvasWithEverything().ToString();
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error << "\n" << svg;
  EXPECT_NE(svg.find("a&lt;b &amp; &quot;c&quot; &apos;d&apos;"),
            std::string::npos);
  EXPECT_NE(svg.find("Title &amp; &lt;stuff&gt;"), std::string::npos);
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
}

TEST(SvgCanvas, WellFormedCheckerRejectsBrokenXml) {
  std::string error;
  EXPECT_FALSE(IsWellFormedXml("<svg><g></svg>", &error));
  EXPECT_FALSE(IsWellFormedXml("<svg><text>a<b</text></svg>", &error));
  EXPECT_FALSE(IsWellFormedXml("<svg x=1/>", &error));
  EXPECT_FALSE(IsWellFormedXml("<svg>&foo;</svg>", &error));
  EXPECT_TRUE(IsWellFormedXml("<svg a=\"1\"><g/>x &amp; y</svg>", &error));
}

TEST(SvgCanvas, XmllintAcceptsOutput) {
  if (!HaveTool("xmllint")) GTEST_SKIP() << "xmllint not installed";
  const std::string path = ::testing::TempDir() + "svg_test_xmllint.svg";
  ASSERT_TRUE(CanvasWithEverything().Write(path).ok());
  EXPECT_EQ(std::system(("xmllint --noout '" + path + "'").c_str()), 0);
  std::remove(path.c_str());
}

TEST(SvgCanvas, RsvgConvertRendersOutput) {
  if (!HaveTool("rsvg-convert")) GTEST_SKIP() << "rsvg-convert not installed";
  const std::string svg_path = ::testing::TempDir() + "svg_test_render.svg";
  const std::string png_path = ::testing::TempDir() + "svg_test_render.png";
  ASSERT_TRUE(CanvasWithEverything().Write(svg_path).ok());
  EXPECT_EQ(std::system(("rsvg-convert -o '" + png_path + "' '" + svg_path +
                         "' 2>/dev/null")
                            .c_str()),
            0);
  EXPECT_FALSE(ReadFile(png_path).empty());
  std::remove(svg_path.c_str());
  std::remove(png_path.c_str());
}

TEST(SvgCanvas, BoundingBoxMinMapsToBottomLeft) {
  const SvgCanvas canvas(2, -3, 12, 2, 1000);
  const Eigen::Vector2d lo = canvas.ToPixel({2, -3});
  const Eigen::Vector2d hi = canvas.ToPixel({12, 2});
  EXPECT_EQ(canvas.width_px(), 1000);
  // Min is left of and below (larger SVG y) max, in the lower-left quadrant.
  EXPECT_LT(lo.x(), 0.5 * canvas.width_px());
  EXPECT_GT(lo.y(), 0.5 * canvas.height_px());
  EXPECT_GT(hi.x(), 0.5 * canvas.width_px());
  EXPECT_LT(hi.y(), 0.5 * canvas.height_px());
  EXPECT_GT(lo.x(), 0.0);
  EXPECT_LT(lo.y(), canvas.height_px());
  // Equal scale on both axes; world +y is SVG -y.
  const Eigen::Vector2d o = canvas.ToPixel({0, 0});
  const Eigen::Vector2d ex = canvas.ToPixel({1, 0}) - o;
  const Eigen::Vector2d ey = canvas.ToPixel({0, 1}) - o;
  EXPECT_NEAR(ex.x(), canvas.scale(), 1e-9);
  EXPECT_NEAR(ex.y(), 0.0, 1e-9);
  EXPECT_NEAR(ey.x(), 0.0, 1e-9);
  EXPECT_NEAR(ey.y(), -canvas.scale(), 1e-9);
  // Height follows the aspect ratio: the plot shows the padded box.
  EXPECT_NEAR((hi - lo).x() / -(hi - lo).y(), 10.0 / 5.0, 1e-9);
  EXPECT_LE(canvas.view_min_x(), 2.0);
  EXPECT_GE(canvas.view_max_y(), 2.0);
}

TEST(SvgCanvas, EllipseSemiAxesMatchCovariance) {
  const SvgCanvas base(-10, -10, 10, 10, 1000);
  SvgCanvas canvas = base;
  ASSERT_TRUE(canvas.CovarianceEllipse(
      {0, 0}, Eigen::Vector2d(4.0, 1.0).asDiagonal(), 1.0, "red", 1.0));
  const std::string svg = canvas.ToString();
  const size_t at = svg.find("<ellipse");
  ASSERT_NE(at, std::string::npos);
  // 1 sigma of diag(4, 1): 2 m along x and 1 m along y, in pixels.
  EXPECT_NEAR(Attribute(svg, "rx", at), 2.0 * canvas.scale(), 0.051);
  EXPECT_NEAR(Attribute(svg, "ry", at), 1.0 * canvas.scale(), 0.051);
  const Eigen::Vector2d c = canvas.ToPixel({0, 0});
  EXPECT_NEAR(Attribute(svg, "cx", at), c.x(), 0.051);
  EXPECT_NEAR(Attribute(svg, "cy", at), c.y(), 0.051);
  // Axis-aligned major axis: no rotation written.
  EXPECT_EQ(svg.find("rotate(", at), std::string::npos);
}

TEST(SvgCanvas, EllipseAxesOfRotatedCovariance) {
  const double theta = 30.0 * kPi / 180.0;
  Eigen::Matrix2d rotation;
  rotation << std::cos(theta), -std::sin(theta), std::sin(theta),
      std::cos(theta);
  const Eigen::Matrix2d cov =
      rotation * Eigen::Vector2d(9.0, 1.0).asDiagonal() * rotation.transpose();
  double a = 0, b = 0, angle = 0;
  ASSERT_TRUE(CovarianceEllipseAxes(cov, 2.0, &a, &b, &angle));
  EXPECT_NEAR(a, 6.0, 1e-9);
  EXPECT_NEAR(b, 2.0, 1e-9);
  // The major axis is defined up to sign.
  EXPECT_NEAR(std::remainder(angle - theta, kPi), 0.0, 1e-9);

  SvgCanvas canvas(-10, -10, 10, 10, 1000);
  ASSERT_TRUE(canvas.CovarianceEllipse({0, 0}, cov, 1.0, "red", 1.0));
  const std::string svg = canvas.ToString();
  // Counter-clockwise in the world is clockwise-negative in SVG (y down).
  const size_t rotate = svg.find("rotate(");
  ASSERT_NE(rotate, std::string::npos) << svg;
  const double degrees = std::strtod(svg.c_str() + rotate + 7, nullptr);
  EXPECT_NEAR(std::remainder(degrees + 30.0, 180.0), 0.0, 0.051);
}

TEST(SvgCanvas, InvalidCovarianceWritesNothing) {
  SvgCanvas canvas(-10, -10, 10, 10, 1000);
  const std::string before = canvas.ToString();
  Eigen::Matrix2d nan_cov = Eigen::Matrix2d::Identity();
  nan_cov(0, 1) = nan_cov(1, 0) = std::nan("");
  Eigen::Matrix2d asymmetric;
  asymmetric << 2, 1, 0, 2;
  EXPECT_FALSE(canvas.CovarianceEllipse({0, 0}, nan_cov, 3, "red", 1));
  EXPECT_FALSE(canvas.CovarianceEllipse(
      {0, 0}, Eigen::Vector2d(1, -1).asDiagonal(), 3, "red", 1));
  EXPECT_FALSE(canvas.CovarianceEllipse(
      {0, 0}, Eigen::Vector2d(1, 0).asDiagonal(), 3, "red", 1));
  EXPECT_FALSE(canvas.CovarianceEllipse({0, 0}, asymmetric, 3, "red", 1));
  EXPECT_FALSE(canvas.CovarianceEllipse({0, 0}, Eigen::Matrix2d::Identity(),
                                        std::nan(""), "red", 1));
  EXPECT_FALSE(canvas.CovarianceEllipse(
      {std::nan(""), 0}, Eigen::Matrix2d::Identity(), 3, "red", 1));
  EXPECT_EQ(canvas.ToString(), before);
}

TEST(SvgCanvas, DegenerateBoundsDoNotDivideByZero) {
  const double nan = std::nan("");
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::vector<double>> boxes = {
      {3, 4, 3, 4},            // single point
      {1, 1, -1, -1},          // empty (inverted)
      {inf, inf, -inf, -inf},  // empty as accumulated by a bounding box
      {nan, 0, nan, 1},        // NaN x
      {0, 0, 100, 0},          // zero height
      {0, 0, 0, 100},          // zero width
      {-1e308, -1, 1e308, 1},  // width overflows
  };
  for (const auto& b : boxes) {
    SvgCanvas canvas(b[0], b[1], b[2], b[3], 500);
    canvas.Polyline({{b[0], b[1]}, {b[2], b[3]}, {0, 0}}, "blue", 1.0);
    canvas.Circle({b[0], b[1]}, 3, "red");
    canvas.SetLegend({{"blue", "x", LegendSymbol::kLine}});
    canvas.EnableScaleBar();
    EXPECT_TRUE(std::isfinite(canvas.scale()) && canvas.scale() > 0)
        << b[0] << " " << b[1] << " " << b[2] << " " << b[3];
    EXPECT_GT(canvas.height_px(), 0);
    EXPECT_LT(canvas.height_px(), 3 * canvas.width_px());
    EXPECT_TRUE(canvas.ToPixel({0, 0}).allFinite());
    const std::string svg = canvas.ToString();
    std::string error;
    EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
    EXPECT_EQ(svg.find("nan"), std::string::npos) << svg;
    EXPECT_EQ(svg.find("inf"), std::string::npos) << svg;
  }
}

TEST(SvgCanvas, LongTrajectoryIsOnePolylineOfRoundedCoordinates) {
  constexpr int kPoses = 100000;
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < kPoses; ++i) {
    const double t = 2.0 * kPi * i / kPoses;
    points.emplace_back(100.0 * std::cos(t) + 0.01 * i,
                        100.0 * std::sin(3 * t));
  }
  SvgCanvas canvas(-100, -100, 1100, 100, 1000);
  canvas.Polyline(points, "#1f77b4", 1.5);
  const std::string svg = canvas.ToString();
  EXPECT_EQ(CountOf(svg, "<polyline"), 1u);
  // At most one decimal anywhere in the document.
  for (const std::string& number : Numbers(svg.substr(svg.find("<rect")))) {
    const size_t dot = number.find('.');
    EXPECT_TRUE(dot == std::string::npos || dot + 2 == number.size()) << number;
  }
  // 1e5 poses at ~12 bytes a point, less after dropping repeated pixels.
  EXPECT_LT(svg.size(), 1500000u);
}

TEST(SvgCanvas, NonFinitePointsBreakThePolyline) {
  SvgCanvas canvas(0, 0, 10, 10);
  canvas.Polyline({{0, 0}, {1, 1}, {std::nan(""), 0}, {5, 5}, {6, 5}}, "b", 1);
  EXPECT_EQ(CountOf(canvas.ToString(), "<polyline"), 2u);
}

TEST(SvgCanvas, FarAwayGeometryIsClipped) {
  SvgCanvas canvas(0, 0, 10, 10, 1000);
  canvas.Polyline({{1, 1}, {5, 5}, {1e12, -3e11}, {2, 2}, {3, 1}}, "b", 1);
  canvas.Segment({1, 1}, {-1e15, 1e15}, "r", 1);
  canvas.Segments({{{1e9, 1e9}, {2e9, 2e9}}}, "r", 1);  // invisible: dropped
  const std::string svg = canvas.ToString();
  EXPECT_EQ(CountOf(svg, "<path"), 0u);
  EXPECT_EQ(CountOf(svg, "<line"), 1u);
  // Every coordinate stays within a few image sizes of the image.
  for (const std::string& number : Numbers(svg.substr(svg.find("<rect")))) {
    EXPECT_LT(std::abs(std::stod(number)), 1e4) << number;
  }
}

TEST(SvgCanvas, NiceScaleBarLengths) {
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(100), 20);
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(50), 10);
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(7), 1);
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(12), 2);
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(30), 5);
  EXPECT_NEAR(SvgCanvas::NiceScaleBarLength(0.3), 0.05, 1e-15);
  EXPECT_DOUBLE_EQ(SvgCanvas::NiceScaleBarLength(0), 1);

  SvgCanvas canvas(0, 0, 100, 50, 1000);  // padded to 110 m wide
  canvas.EnableScaleBar();
  EXPECT_NE(canvas.ToString().find(">20 m</text>"), std::string::npos);
}

TEST(SvgCanvas, LegendAvoidsCrowdedCorner) {
  SvgCanvas canvas(0, 0, 100, 100, 1000);
  // Fill the top-right quarter of the world densely.
  for (int i = 0; i <= 55; ++i) {  // y from 50 m to the top of the view
    canvas.Polyline({{50, 50.0 + i}, {100, 50.0 + i}}, "b", 1);
  }
  canvas.SetLegend({{"b", "a fairly long legend label", LegendSymbol::kLine}});
  const std::string svg = canvas.ToString();
  const size_t at = svg.find("fill-opacity=\"0.88\"");
  ASSERT_NE(at, std::string::npos);
  const size_t rect = svg.rfind("<rect", at);
  const double x = Attribute(svg, "x", rect);
  EXPECT_LT(x, 0.5 * canvas.width_px()) << "legend should move to the left";
}

TEST(SvgCanvas, LegendGoesBelowThePlotWhenNoPlaceIsFree) {
  SvgCanvas canvas(0, -1, 100, 1, 1000);  // a corridor: a short, wide plot
  const int base_height = canvas.height_px();
  canvas.Polyline({{0, 0}, {100, 0}}, "b", 2);
  canvas.SetLegend({{"b", "one", LegendSymbol::kLine},
                    {"r", "two", LegendSymbol::kDot},
                    {"g", "three", LegendSymbol::kDashedLine},
                    {"k", "four", LegendSymbol::kEllipse},
                    {"k", "five", LegendSymbol::kLine}});
  EXPECT_GT(canvas.height_px(), base_height);
  const std::string svg = canvas.ToString();
  const size_t at = svg.find("fill-opacity=\"0.88\"");
  ASSERT_NE(at, std::string::npos);
  const double y = Attribute(svg, "y", svg.rfind("<rect", at));
  EXPECT_GT(y, canvas.ToPixel({0, -1}).y()) << "legend should be below";
  EXPECT_NEAR(Attribute(svg, "height"), canvas.height_px(), 0.0);
  std::string error;
  EXPECT_TRUE(IsWellFormedXml(svg, &error)) << error;
}

TEST(SvgCanvas, WriteToUnwritablePathNamesThePath) {
  const std::string path = "/nonexistent-dir-splam/picture.svg";
  const Status status = SvgCanvas(0, 0, 1, 1).Write(path);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find(path), std::string::npos) << status.message();
}

}  // namespace
}  // namespace splam
