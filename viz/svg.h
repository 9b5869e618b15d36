// SvgCanvas: a small SVG writer in world coordinates (metres, y up).
//
// Layout: the image is `width_px` wide; a plot area with equal scale in x and
// y shows the world bounding box given at construction (padded by 5% and
// widened to an aspect ratio within [1:5, 2:1] so that a straight-line run
// still gives a readable picture). A band above the plot holds the title and a
// band below it the scale bar. World y (up) maps to SVG y (down):
//   px = plot_left + (x - min_x) * s,   py = plot_top + (max_y - y) * s.
//
// Output is kept compact for trajectories of 1e5 poses: coordinates are
// rounded to 0.1 px, a trajectory is one <polyline> (consecutive duplicate
// pixels dropped), many segments are one <path>, and geometry far outside the
// image is clipped away (Liang-Barsky) so absurd coordinates cannot blow up
// the file or the renderer. Non-finite points break a polyline.
//
// Title, legend and scale bar are rendered last (on top) by ToString(); the
// legend goes where no drawn geometry is, or below the plot (see SetLegend).
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "factors/status.h"

namespace splam {

/// Semi-axes (n_sigma standard deviations, in the units of `covariance`) and
/// the angle of the major axis from +x (radians, counter-clockwise) of the
/// ellipse x^T C^-1 x = n_sigma^2. False (outputs untouched) unless the matrix
/// is finite, symmetric (to 1e-9 relative) and positive definite and n_sigma
/// is finite and positive.
bool CovarianceEllipseAxes(const Eigen::Matrix2d& covariance, double n_sigma,
                           double* semi_major, double* semi_minor,
                           double* angle_radians);

/// Escapes &, <, >, " and ' for XML text and attribute values.
std::string XmlEscape(const std::string& text);

enum class LegendSymbol { kLine, kDashedLine, kDot, kEllipse };

struct LegendEntry {
  std::string colour;
  std::string label;
  LegendSymbol symbol = LegendSymbol::kLine;
};

enum class TextAnchor { kStart, kMiddle, kEnd };

class SvgCanvas {
 public:
  /// World bounding box in metres. Inverted, non-finite or empty boxes (no
  /// points: pass min > max) fall back to a 2 m box around the finite part or
  /// the origin; a single point gets a 2 m box around it. `width_px` is
  /// clamped to [100, 100000].
  SvgCanvas(double min_x, double min_y, double max_x, double max_y,
            int width_px = 1000);

  int width_px() const { return width_px_; }
  /// Includes the band added below the plot for a legend that fits nowhere
  /// inside it (see SetLegend).
  int height_px() const;
  /// Pixels per metre.
  double scale() const { return scale_; }
  /// Multiplier for font sizes, margins and line widths: width_px / 1000,
  /// clamped to [0.8, 4] (text stays readable on small pictures). Callers use
  /// it to size strokes and markers.
  double ui_scale() const { return ui_; }
  /// The (padded) world box shown by the plot area.
  double view_min_x() const { return min_x_; }
  double view_min_y() const { return min_y_; }
  double view_max_x() const { return max_x_; }
  double view_max_y() const { return max_y_; }

  /// World (x, y) [m] -> SVG pixel (x right, y down), unrounded.
  Eigen::Vector2d ToPixel(const Eigen::Vector2d& world) const;

  /// One <polyline> per visible run of points; nothing for < 2 points.
  void Polyline(const std::vector<Eigen::Vector2d>& points,
                const std::string& stroke, double width_px,
                double opacity = 1.0, bool dashed = false);
  void Segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
               const std::string& stroke, double width_px, double opacity = 1.0,
               bool dashed = false);
  /// Many independent segments as a single <path>.
  void Segments(
      const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& segments,
      const std::string& stroke, double width_px, double opacity = 1.0,
      bool dashed = false);
  void Circle(const Eigen::Vector2d& center, double radius_px,
              const std::string& fill, double opacity = 1.0);
  /// The n_sigma ellipse of a 2x2 world covariance [m^2]. Returns false and
  /// writes nothing when the covariance is not finite/symmetric/SPD or the
  /// center is not finite.
  bool CovarianceEllipse(const Eigen::Vector2d& center,
                         const Eigen::Matrix2d& covariance, double n_sigma,
                         const std::string& stroke, double width_px,
                         double opacity = 1.0, const std::string& fill = "none",
                         double fill_opacity = 0.0);
  void TextAtPixel(const Eigen::Vector2d& pixel, const std::string& text,
                   double size_px, const std::string& colour = "#222",
                   TextAnchor anchor = TextAnchor::kStart);
  void TextAtWorld(const Eigen::Vector2d& world, const std::string& text,
                   double size_px, const std::string& colour = "#222",
                   TextAnchor anchor = TextAnchor::kStart);

  /// Centered in the band above the plot; the subtitle goes under it.
  void SetTitle(const std::string& title, const std::string& subtitle = "");
  /// The legend goes inside the plot, at the first of the corners, then edge
  /// midpoints, then the centre, that no drawn geometry touches; if there is
  /// none it goes in a band below the plot, which makes the image taller.
  void SetLegend(const std::vector<LegendEntry>& entries);
  /// A bar of a round length (1, 2 or 5 x 10^k m, about a fifth of the plot
  /// width) in the band below the plot.
  void EnableScaleBar(bool enable = true) { scale_bar_ = enable; }

  std::string ToString() const;
  /// Error naming `path` if it cannot be written.
  Status Write(const std::string& path) const;

  /// The scale bar length [m] for a plot `plot_width_m` wide.
  static double NiceScaleBarLength(double plot_width_m);

 private:
  struct Clipped {
    bool visible = false;
    Eigen::Vector2d a, b;
    bool clipped_start = false, clipped_end = false;
  };
  Clipped ClipPixelSegment(const Eigen::Vector2d& a,
                           const Eigen::Vector2d& b) const;
  void Mark(const Eigen::Vector2d& pixel, int weight = 1);
  void MarkSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b);
  void MarkBox(double x0, double y0, double x1, double y1);
  long OccupancyOfBox(double x0, double y0, double x1, double y1) const;
  std::string StrokeAttributes(const std::string& stroke, double width_px,
                               double opacity, bool dashed) const;
  struct LegendLayout {
    bool inside = true;
    double box_x = 0, box_y = 0, box_w = 0, box_h = 0;
    std::vector<Eigen::Vector2d> anchors;  ///< swatch left end, row centre.
    int extra_height = 0;                  ///< added below the base image.
  };
  LegendLayout LayoutLegend() const;
  void RenderLegend(const LegendLayout& layout, std::string* out) const;
  void RenderDecorations(std::string* out) const;

  int width_px_ = 1000;
  int height_px_ = 0;  ///< without a legend band.
  double ui_ = 1.0;
  double min_x_ = 0, min_y_ = 0, max_x_ = 0, max_y_ = 0;
  double scale_ = 1.0;
  double plot_left_ = 0, plot_top_ = 0, plot_width_ = 0, plot_height_ = 0;

  std::string body_;
  std::string title_, subtitle_;
  std::vector<LegendEntry> legend_;
  bool scale_bar_ = false;

  // Coarse occupancy of the image (counts of drawn samples per cell), used to
  // put the legend where it hides the least.
  double cell_px_ = 20.0;
  int grid_cols_ = 0, grid_rows_ = 0;
  std::vector<unsigned> grid_;
};

}  // namespace splam
