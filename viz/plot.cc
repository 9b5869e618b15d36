#include "viz/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "viz/svg.h"

namespace splam {
namespace {

constexpr double kBoxWidth = 160.0;
constexpr double kBoxHeight = 90.0;

std::string Format(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.4g", v);
  return buffer;
}

double NiceStep(double range) {
  if (!(range > 0.0)) return 1.0;
  const double raw = range / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10.0 * p;
}

}  // namespace

Status WriteLinePlotSvg(const std::string& path,
                        const std::vector<PlotSeries>& series,
                        const PlotOptions& options) {
  double x_min = 1e300, x_max = -1e300, y_min = 0.0, y_max = -1e300;
  for (const PlotSeries& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      y_max = std::max(y_max, s.y[i]);
      y_min = std::min(y_min, s.y[i]);
    }
  }
  if (options.y_min < options.y_max) {
    y_min = options.y_min;
    y_max = options.y_max;
  }
  if (!(x_max > x_min)) x_max = x_min + 1.0;
  if (!(x_min < 1e300)) x_min = 0.0, x_max = 1.0;
  if (!(y_max > y_min)) y_max = y_min + 1.0;
  auto to_box = [&](double x, double y) {
    const double yc = std::min(std::max(y, y_min), y_max);
    return Eigen::Vector2d(kBoxWidth * (x - x_min) / (x_max - x_min),
                           kBoxHeight * (yc - y_min) / (y_max - y_min));
  };
  SvgCanvas canvas(-14.0, -12.0, kBoxWidth + 4.0, kBoxHeight + 2.0,
                   options.width_px);
  const double ui = canvas.ui_scale();
  // Axes, ticks and grid.
  canvas.Segment(to_box(x_min, y_min), to_box(x_max, y_min), "#444", 1.2 * ui);
  canvas.Segment(to_box(x_min, y_min), to_box(x_min, y_max), "#444", 1.2 * ui);
  const double ys = NiceStep(y_max - y_min);
  for (double y = std::ceil(y_min / ys) * ys; y <= y_max + 1e-9 * ys; y += ys) {
    canvas.Segment(to_box(x_min, y), to_box(x_max, y), "#ddd", 0.6 * ui);
    canvas.TextAtWorld(to_box(x_min, y) + Eigen::Vector2d(-1.5, -1.0),
                       Format(y), 11 * ui, "#444", TextAnchor::kEnd);
  }
  const double xs = NiceStep(x_max - x_min);
  for (double x = std::ceil(x_min / xs) * xs; x <= x_max + 1e-9 * xs; x += xs) {
    canvas.TextAtWorld(to_box(x, y_min) + Eigen::Vector2d(0.0, -5.0), Format(x),
                       11 * ui, "#444", TextAnchor::kMiddle);
  }
  canvas.TextAtWorld(Eigen::Vector2d(kBoxWidth / 2, -10.5), options.x_label,
                     12 * ui, "#222", TextAnchor::kMiddle);
  canvas.TextAtWorld(Eigen::Vector2d(-13.5, kBoxHeight + 1.0), options.y_label,
                     12 * ui, "#222", TextAnchor::kStart);
  std::vector<LegendEntry> legend;
  for (const PlotSeries& s : series) {
    std::vector<Eigen::Vector2d> points;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        points.push_back(to_box(s.x[i], s.y[i]));
      }
    }
    canvas.Polyline(points, s.colour, 1.6 * ui, 1.0, s.dashed);
    if (s.label.empty()) continue;
    LegendEntry e;
    e.colour = s.colour;
    e.label = s.label;
    legend.push_back(e);
  }
  canvas.SetTitle(options.title, options.subtitle);
  canvas.SetLegend(legend);
  return canvas.Write(path);
}

}  // namespace splam
