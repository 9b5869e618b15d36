#include "viz/line_map_svg.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "viz/svg.h"
#include "viz/text_file.h"

namespace splam {

std::string RenderLineMapSvg(const LineMapPicture& p) {
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  auto add = [&](const Eigen::Vector2d& q) {
    if (!q.allFinite()) return;
    min_x = std::min(min_x, q(0));
    min_y = std::min(min_y, q(1));
    max_x = std::max(max_x, q(0));
    max_y = std::max(max_y, q(1));
  };
  for (const auto& s : p.true_walls) add(s.first), add(s.second);
  for (const auto& s : p.map_segments) add(s.first), add(s.second);
  for (const auto& s : p.rejected_segments) add(s.first), add(s.second);
  for (const auto& q : p.trajectory) add(q);
  for (const auto& q : p.reference_trajectory) add(q);
  for (const auto& q : p.scan_points) add(q);
  for (const auto& q : p.waypoints) add(q);
  if (p.has_start) add(p.start.head<2>());
  SvgCanvas canvas(min_x, min_y, max_x, max_y, p.width_px);
  const double ui = canvas.ui_scale();
  std::vector<LegendEntry> legend;
  if (!p.cloud_points.empty()) {
    for (const auto& q : p.cloud_points) {
      if (q(0) >= min_x && q(0) <= max_x && q(1) >= min_y && q(1) <= max_y)
        canvas.Circle(q, 0.9 * ui, "#7f7f7f", 0.5);
    }
    legend.push_back(
        {"#7f7f7f", "all scans (at the estimate)", LegendSymbol::kDot});
  }
  const std::string n = std::to_string(p.end_scans);
  for (const auto& [points, colour, label] :
       {std::make_tuple(&p.first_scan_points, "#ff7f0e",
                        "first " + n + " scans"),
        std::make_tuple(&p.last_scan_points, "#8c564b",
                        "last " + n + " scans")}) {
    if (points->empty()) continue;
    for (const auto& q : *points) {
      if (q(0) >= min_x && q(0) <= max_x && q(1) >= min_y && q(1) <= max_y)
        canvas.Circle(q, 1.1 * ui, colour, 0.7);
    }
    legend.push_back({colour, label, LegendSymbol::kDot});
  }
  if (!p.true_walls.empty()) {
    canvas.Segments(p.true_walls, "#9a9a9a", 3.0 * ui, 0.8);
    legend.push_back({"#9a9a9a", "walls (truth)", LegendSymbol::kLine});
  }
  if (!p.odometry_trajectory.empty()) {
    canvas.Polyline(p.odometry_trajectory, "#bcbd22", 1.2 * ui, 0.8, true);
    legend.push_back({"#bcbd22", "odometry", LegendSymbol::kDashedLine});
  }
  if (!p.reference_trajectory.empty()) {
    canvas.Polyline(p.reference_trajectory, "#2ca02c", 1.5 * ui, 0.8, true);
    legend.push_back(
        {"#2ca02c", "reference trajectory", LegendSymbol::kDashedLine});
  }
  if (!p.trajectory.empty()) {
    canvas.Polyline(p.trajectory, "#1f77b4", 1.5 * ui, 0.9);
    legend.push_back({"#1f77b4", "estimated trajectory", LegendSymbol::kLine});
  }
  if (!p.map_segments.empty()) {
    canvas.Segments(p.map_segments, "#d62728", 2.0 * ui, 0.9);
    legend.push_back({"#d62728", "line segments (map)", LegendSymbol::kLine});
  }
  if (!p.rejected_segments.empty()) {
    canvas.Segments(p.rejected_segments, "#f2a0a0", 1.0 * ui, 0.9);
    legend.push_back({"#f2a0a0", "line segments rejected by the robust loss",
                      LegendSymbol::kLine});
  }
  if (!p.scan_points.empty()) {
    for (const auto& q : p.scan_points)
      canvas.Circle(q, 1.3 * ui, "#17becf", 0.9);
    legend.push_back({"#17becf", "last scan", LegendSymbol::kDot});
  }
  for (const auto& q : p.waypoints) canvas.Circle(q, 3.0 * ui, "#9467bd", 0.8);
  if (!p.waypoints.empty())
    legend.push_back({"#9467bd", "waypoints", LegendSymbol::kDot});
  if (p.has_start) {
    const double len = 0.05 * std::max(max_x - min_x, max_y - min_y);
    const Eigen::Vector2d tip =
        p.start.head<2>() +
        len * Eigen::Vector2d(std::cos(p.start(2)), std::sin(p.start(2)));
    canvas.Segment(p.start.head<2>(), tip, "#ff0000", 2.5 * ui);
    canvas.Circle(p.start.head<2>(), 4.0 * ui, "#ff0000");
    legend.push_back({"#ff0000", "start pose", LegendSymbol::kDot});
  }
  canvas.SetTitle(p.title, p.subtitle);
  canvas.SetLegend(legend);
  canvas.EnableScaleBar();
  return canvas.ToString();
}

Status WriteLineMapSvg(const std::string& path, const LineMapPicture& picture) {
  return WriteTextFile(path, RenderLineMapSvg(picture), "line map SVG");
}

}  // namespace splam
