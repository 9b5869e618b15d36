// Line plots (NEES over time with chi-square bounds, latencies, ...) as SVG,
// on SvgCanvas: the data are mapped into a fixed 160 x 90 plot box so that x
// and y may have any units and ranges.
#pragma once

#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

struct PlotSeries {
  std::string label;
  std::string colour;
  std::vector<double> x;
  std::vector<double> y;
  bool dashed = false;
};

struct PlotOptions {
  std::string title;
  std::string subtitle;
  std::string x_label;
  std::string y_label;
  /// y range; when y_min >= y_max it is taken from the data (from 0).
  double y_min = 0.0;
  double y_max = 0.0;
  int width_px = 1000;
};

Status WriteLinePlotSvg(const std::string& path,
                        const std::vector<PlotSeries>& series,
                        const PlotOptions& options);

}  // namespace splam
