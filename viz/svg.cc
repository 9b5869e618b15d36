#include "viz/svg.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "viz/text_file.h"

namespace splam {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool IsFinite(const Eigen::Vector2d& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y());
}

// Appends `v` rounded to 0.1 with no trailing ".0" and no "-0".
void AppendNumber(double v, std::string* out) {
  double r = std::round(v * 10.0) / 10.0;
  if (r == 0.0) r = 0.0;  // turns -0 into 0
  char buf[40];
  int n = std::snprintf(buf, sizeof(buf), "%.1f", r);
  if (n >= 2 && buf[n - 1] == '0' && buf[n - 2] == '.') n -= 2;
  out->append(buf, n);
}

std::string Number(double v) {
  std::string s;
  AppendNumber(v, &s);
  return s;
}

// An opacity in [0, 1] with at most 3 digits (SVG 1.1 takes no percentages).
std::string Opacity(double v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%.3g",
                std::isfinite(v) ? std::clamp(v, 0.0, 1.0) : 1.0);
  return buf;
}

// Number of UTF-8 code points (an estimate of the rendered width).
int CodePoints(const std::string& s) {
  int n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

const char* AnchorName(TextAnchor anchor) {
  switch (anchor) {
    case TextAnchor::kMiddle:
      return "middle";
    case TextAnchor::kEnd:
      return "end";
    default:
      return "start";
  }
}

void AppendText(double x, double y, const std::string& text, double size,
                const std::string& colour, TextAnchor anchor,
                const std::string& extra, std::string* out) {
  *out += "<text x=\"" + Number(x) + "\" y=\"" + Number(y) + "\" font-size=\"" +
          Number(size) + "\" fill=\"" + XmlEscape(colour) + "\"";
  if (anchor != TextAnchor::kStart) {
    *out += std::string(" text-anchor=\"") + AnchorName(anchor) + "\"";
  }
  *out += extra + ">" + XmlEscape(text) + "</text>\n";
}

}  // namespace

bool CovarianceEllipseAxes(const Eigen::Matrix2d& covariance, double n_sigma,
                           double* semi_major, double* semi_minor,
                           double* angle_radians) {
  if (!covariance.allFinite() || !std::isfinite(n_sigma) || n_sigma <= 0) {
    return false;
  }
  const double asym = std::abs(covariance(0, 1) - covariance(1, 0));
  if (asym > 1e-9 * covariance.cwiseAbs().maxCoeff()) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(covariance);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Vector2d lambda = eig.eigenvalues();  // ascending
  if (!(lambda(0) > 0.0) || !std::isfinite(lambda(1))) return false;
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  *semi_major = n_sigma * std::sqrt(lambda(1));
  *semi_minor = n_sigma * std::sqrt(lambda(0));
  *angle_radians = std::atan2(major.y(), major.x());
  return true;
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // XML 1.0 forbids control characters other than tab, LF and CR.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' &&
            c != '\r') {
          out += ' ';
        } else {
          out += c;
        }
    }
  }
  return out;
}

SvgCanvas::SvgCanvas(double min_x, double min_y, double max_x, double max_y,
                     int width_px) {
  width_px_ = std::clamp(width_px, 100, 100000);
  ui_ = std::clamp(width_px_ / 1000.0, 0.8, 4.0);

  // An axis is usable if finite and not inverted; otherwise it collapses onto
  // the origin (or onto whatever finite end it has).
  auto sanitize = [](double* lo, double* hi) {
    const bool flo = std::isfinite(*lo), fhi = std::isfinite(*hi);
    if (flo && fhi && *lo <= *hi && std::isfinite(*hi - *lo)) return;
    const double c = flo && !fhi ? *lo : (fhi && !flo ? *hi : 0.0);
    *lo = *hi = c;
  };
  sanitize(&min_x, &max_x);
  sanitize(&min_y, &max_y);

  const double cx = 0.5 * (min_x + max_x), cy = 0.5 * (min_y + max_y);
  double w = max_x - min_x, h = max_y - min_y;
  const double extent = std::max(w, h);
  const double magnitude = std::max({1.0, std::abs(cx), std::abs(cy)});
  if (extent <= 1e-12 * magnitude) {
    w = h = 2.0;  // a single point (or nothing): a 2 m box around it
  } else {
    w += 0.1 * extent;
    h += 0.1 * extent;
  }
  // Keep the aspect ratio readable: a straight run still gets some height,
  // a tall map does not become a ribbon.
  if (h < 0.2 * w) h = 0.2 * w;
  if (h > 2.0 * w) w = 0.5 * h;
  min_x_ = cx - 0.5 * w;
  max_x_ = cx + 0.5 * w;
  min_y_ = cy - 0.5 * h;
  max_y_ = cy + 0.5 * h;

  plot_left_ = 20.0 * ui_;
  plot_top_ = 56.0 * ui_;
  const double bottom = 40.0 * ui_;
  plot_width_ = width_px_ - 2.0 * plot_left_;
  scale_ = plot_width_ / w;
  plot_height_ = h * scale_;
  height_px_ = static_cast<int>(std::ceil(plot_top_ + plot_height_ + bottom));

  cell_px_ = 10.0 * ui_;
  grid_cols_ = static_cast<int>(std::ceil(width_px_ / cell_px_));
  grid_rows_ = static_cast<int>(std::ceil(height_px_ / cell_px_));
  grid_.assign(static_cast<size_t>(grid_cols_) * grid_rows_, 0u);
}

Eigen::Vector2d SvgCanvas::ToPixel(const Eigen::Vector2d& world) const {
  return {plot_left_ + (world.x() - min_x_) * scale_,
          plot_top_ + (max_y_ - world.y()) * scale_};
}

SvgCanvas::Clipped SvgCanvas::ClipPixelSegment(const Eigen::Vector2d& a,
                                               const Eigen::Vector2d& b) const {
  // Liang-Barsky against the image grown by one image size on every side:
  // everything visible survives and coordinates stay small.
  const double x0 = -width_px_, x1 = 2.0 * width_px_;
  const double y0 = -height_px_, y1 = 2.0 * height_px_;
  const Eigen::Vector2d d = b - a;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - x0, x1 - a.x(), a.y() - y0, y1 - a.y()};
  double t0 = 0.0, t1 = 1.0;
  Clipped c;
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return c;
    } else {
      const double r = q[i] / p[i];
      if (p[i] < 0.0) {
        if (r > t1) return c;
        t0 = std::max(t0, r);
      } else {
        if (r < t0) return c;
        t1 = std::min(t1, r);
      }
    }
  }
  c.visible = true;
  c.clipped_start = t0 > 0.0;
  c.clipped_end = t1 < 1.0;
  c.a = c.clipped_start ? Eigen::Vector2d(a + t0 * d) : a;
  c.b = c.clipped_end ? Eigen::Vector2d(a + t1 * d) : b;
  return c;
}

void SvgCanvas::Mark(const Eigen::Vector2d& pixel, int weight) {
  if (!IsFinite(pixel) || pixel.x() < 0 || pixel.y() < 0) return;
  const int col = static_cast<int>(pixel.x() / cell_px_);
  const int row = static_cast<int>(pixel.y() / cell_px_);
  if (col >= grid_cols_ || row >= grid_rows_) return;
  unsigned& cell = grid_[static_cast<size_t>(row) * grid_cols_ + col];
  cell = std::min(cell + static_cast<unsigned>(weight), 1u << 30);
}

void SvgCanvas::MarkSegment(const Eigen::Vector2d& a,
                            const Eigen::Vector2d& b) {
  const double len = (b - a).norm();
  const int cap = 4 * (grid_cols_ + grid_rows_);
  const int steps =
      std::min(cap, static_cast<int>(std::ceil(len / (0.5 * cell_px_))));
  for (int i = 1; i <= steps; ++i) Mark(a + (b - a) * (double(i) / steps));
  Mark(a);
}

void SvgCanvas::MarkBox(double x0, double y0, double x1, double y1) {
  for (double y = y0; y <= y1; y += 0.5 * cell_px_) {
    for (double x = x0; x <= x1; x += 0.5 * cell_px_) Mark({x, y});
  }
}

long SvgCanvas::OccupancyOfBox(double x0, double y0, double x1,
                               double y1) const {
  const int c0 = std::max(0, static_cast<int>(x0 / cell_px_));
  const int r0 = std::max(0, static_cast<int>(y0 / cell_px_));
  const int c1 = std::min(grid_cols_ - 1, static_cast<int>(x1 / cell_px_));
  const int r1 = std::min(grid_rows_ - 1, static_cast<int>(y1 / cell_px_));
  long sum = 0;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      sum += grid_[static_cast<size_t>(r) * grid_cols_ + c];
    }
  }
  return sum;
}

std::string SvgCanvas::StrokeAttributes(const std::string& stroke,
                                        double width_px, double opacity,
                                        bool dashed) const {
  std::string s = " fill=\"none\" stroke=\"" + XmlEscape(stroke) +
                  "\" stroke-width=\"" + Number(std::max(0.1, width_px)) + "\"";
  if (opacity < 1.0) s += " opacity=\"" + Opacity(opacity) + "\"";
  if (dashed) {
    const double w = std::max(1.0, width_px);
    s += " stroke-dasharray=\"" + Number(4 * w) + "," + Number(3 * w) + "\"";
  }
  return s;
}

void SvgCanvas::Polyline(const std::vector<Eigen::Vector2d>& points,
                         const std::string& stroke, double width_px,
                         double opacity, bool dashed) {
  const std::string attributes =
      StrokeAttributes(stroke, width_px, opacity, dashed) +
      " stroke-linejoin=\"round\" stroke-linecap=\"round\"";
  std::vector<Eigen::Vector2d> run;
  auto flush = [&]() {
    std::string coords, last, current;
    int unique = 0;
    for (size_t i = 0; i < run.size(); ++i) {
      current.clear();
      AppendNumber(run[i].x(), &current);
      current += ',';
      AppendNumber(run[i].y(), &current);
      if (current == last) continue;
      if (unique > 0) coords += ' ';
      coords += current;
      last.swap(current);
      ++unique;
      if (i > 0) MarkSegment(run[i - 1], run[i]);
    }
    if (unique >= 2) {
      body_ += "<polyline points=\"" + coords + "\"" + attributes + "/>\n";
    }
    run.clear();
  };
  bool have_previous = false;
  Eigen::Vector2d previous;
  for (const Eigen::Vector2d& point : points) {
    const Eigen::Vector2d pixel = ToPixel(point);
    if (!IsFinite(pixel)) {
      flush();
      have_previous = false;
      continue;
    }
    if (have_previous) {
      const Clipped c = ClipPixelSegment(previous, pixel);
      if (!c.visible) {
        flush();
      } else {
        if (run.empty() || c.clipped_start) {
          flush();
          run.push_back(c.a);
        }
        run.push_back(c.b);
        if (c.clipped_end) flush();
      }
    }
    previous = pixel;
    have_previous = true;
  }
  flush();
}

void SvgCanvas::Segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const std::string& stroke, double width_px,
                        double opacity, bool dashed) {
  const Eigen::Vector2d pa = ToPixel(a), pb = ToPixel(b);
  if (!IsFinite(pa) || !IsFinite(pb)) return;
  const Clipped c = ClipPixelSegment(pa, pb);
  if (!c.visible) return;
  body_ += "<line x1=\"" + Number(c.a.x()) + "\" y1=\"" + Number(c.a.y()) +
           "\" x2=\"" + Number(c.b.x()) + "\" y2=\"" + Number(c.b.y()) + "\"" +
           StrokeAttributes(stroke, width_px, opacity, dashed) +
           " stroke-linecap=\"round\"/>\n";
  MarkSegment(c.a, c.b);
}

void SvgCanvas::Segments(
    const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& segments,
    const std::string& stroke, double width_px, double opacity, bool dashed) {
  std::string d;
  for (const auto& [a, b] : segments) {
    const Eigen::Vector2d pa = ToPixel(a), pb = ToPixel(b);
    if (!IsFinite(pa) || !IsFinite(pb)) continue;
    const Clipped c = ClipPixelSegment(pa, pb);
    if (!c.visible) continue;
    if (!d.empty()) d += ' ';
    d += 'M';
    AppendNumber(c.a.x(), &d);
    d += ' ';
    AppendNumber(c.a.y(), &d);
    d += 'L';
    AppendNumber(c.b.x(), &d);
    d += ' ';
    AppendNumber(c.b.y(), &d);
    MarkSegment(c.a, c.b);
  }
  if (d.empty()) return;
  body_ += "<path d=\"" + d + "\"" +
           StrokeAttributes(stroke, width_px, opacity, dashed) +
           " stroke-linecap=\"round\"/>\n";
}

void SvgCanvas::Circle(const Eigen::Vector2d& center, double radius_px,
                       const std::string& fill, double opacity) {
  const Eigen::Vector2d p = ToPixel(center);
  if (!IsFinite(p) || !std::isfinite(radius_px) || radius_px <= 0) return;
  if (p.x() < -radius_px || p.y() < -radius_px ||
      p.x() > width_px_ + radius_px || p.y() > height_px_ + radius_px) {
    return;
  }
  body_ += "<circle cx=\"" + Number(p.x()) + "\" cy=\"" + Number(p.y()) +
           "\" r=\"" + Number(std::max(0.1, radius_px)) + "\" fill=\"" +
           XmlEscape(fill) + "\"";
  if (opacity < 1.0) body_ += " opacity=\"" + Opacity(opacity) + "\"";
  body_ += "/>\n";
  MarkBox(p.x() - radius_px, p.y() - radius_px, p.x() + radius_px,
          p.y() + radius_px);
}

bool SvgCanvas::CovarianceEllipse(const Eigen::Vector2d& center,
                                  const Eigen::Matrix2d& covariance,
                                  double n_sigma, const std::string& stroke,
                                  double width_px, double opacity,
                                  const std::string& fill,
                                  double fill_opacity) {
  double a = 0, b = 0, angle = 0;
  if (!CovarianceEllipseAxes(covariance, n_sigma, &a, &b, &angle)) {
    return false;
  }
  const Eigen::Vector2d p = ToPixel(center);
  if (!IsFinite(p)) return false;
  const double rx = a * scale_, ry = b * scale_;
  if (!std::isfinite(rx)) return false;
  // World angle is counter-clockwise with y up; SVG rotates clockwise with y
  // down, so the sign flips.
  const double degrees = -angle * 180.0 / kPi;
  body_ += "<ellipse cx=\"" + Number(p.x()) + "\" cy=\"" + Number(p.y()) +
           "\" rx=\"" + Number(rx) + "\" ry=\"" + Number(ry) + "\"";
  if (Number(degrees) != "0") {
    body_ += " transform=\"rotate(" + Number(degrees) + " " + Number(p.x()) +
             " " + Number(p.y()) + ")\"";
  }
  std::string attributes = StrokeAttributes(stroke, width_px, opacity, false);
  if (fill != "none") {
    attributes.replace(attributes.find(" fill=\"none\""), 12,
                       " fill=\"" + XmlEscape(fill) + "\" fill-opacity=\"" +
                           Opacity(fill_opacity) + "\"");
  }
  body_ += attributes + "/>\n";
  const double c = std::cos(angle), s = std::sin(angle);
  for (int i = 0; i < 16; ++i) {
    const double t = 2.0 * kPi * i / 16;
    const double ex = rx * std::cos(t), ey = ry * std::sin(t);
    Mark(p + Eigen::Vector2d(c * ex - s * ey, -(s * ex + c * ey)));
  }
  return true;
}

void SvgCanvas::TextAtPixel(const Eigen::Vector2d& pixel,
                            const std::string& text, double size_px,
                            const std::string& colour, TextAnchor anchor) {
  if (!IsFinite(pixel) || !(size_px > 0)) return;
  AppendText(pixel.x(), pixel.y(), text, size_px, colour, anchor, "", &body_);
  const double w = 0.6 * size_px * CodePoints(text);
  const double x0 = anchor == TextAnchor::kStart    ? pixel.x()
                    : anchor == TextAnchor::kMiddle ? pixel.x() - 0.5 * w
                                                    : pixel.x() - w;
  MarkBox(x0, pixel.y() - size_px, x0 + w, pixel.y());
}

void SvgCanvas::TextAtWorld(const Eigen::Vector2d& world,
                            const std::string& text, double size_px,
                            const std::string& colour, TextAnchor anchor) {
  TextAtPixel(ToPixel(world), text, size_px, colour, anchor);
}

void SvgCanvas::SetTitle(const std::string& title,
                         const std::string& subtitle) {
  title_ = title;
  subtitle_ = subtitle;
}

void SvgCanvas::SetLegend(const std::vector<LegendEntry>& entries) {
  legend_ = entries;
}

double SvgCanvas::NiceScaleBarLength(double plot_width_m) {
  const double target = plot_width_m / 5.0;
  if (!std::isfinite(target) || target <= 0.0) return 1.0;
  const double base = std::pow(10.0, std::floor(std::log10(target)));
  const double m = target / base;
  return (m >= 5.0 ? 5.0 : m >= 2.0 ? 2.0 : 1.0) * base;
}

void SvgCanvas::RenderDecorations(std::string* out) const {
  if (!title_.empty()) {
    AppendText(0.5 * width_px_, 26.0 * ui_, title_, 20.0 * ui_, "#111",
               TextAnchor::kMiddle, " font-weight=\"bold\"", out);
  }
  if (!subtitle_.empty()) {
    AppendText(0.5 * width_px_, 46.0 * ui_, subtitle_, 13.0 * ui_, "#555",
               TextAnchor::kMiddle, "", out);
  }

  if (scale_bar_) {
    const double length_m = NiceScaleBarLength(max_x_ - min_x_);
    const double length_px = length_m * scale_;
    const double x0 = plot_left_, x1 = plot_left_ + length_px;
    const double y = plot_top_ + plot_height_ + 22.0 * ui_;
    const double tick = 5.0 * ui_;
    *out += "<path d=\"M" + Number(x0) + " " + Number(y - tick) + "V" +
            Number(y + tick) + "M" + Number(x0) + " " + Number(y) + "H" +
            Number(x1) + "M" + Number(x1) + " " + Number(y - tick) + "V" +
            Number(y + tick) +
            "\" fill=\"none\" stroke=\"#222\" stroke-width=\"" +
            Number(2.0 * ui_) + "\"/>\n";
    char label[48];
    std::snprintf(label, sizeof(label), "%g m", length_m);
    AppendText(x1 + 8.0 * ui_, y + 4.5 * ui_, label, 13.0 * ui_, "#222",
               TextAnchor::kStart, "", out);
  }

  if (!legend_.empty()) RenderLegend(LayoutLegend(), out);
}

SvgCanvas::LegendLayout SvgCanvas::LayoutLegend() const {
  LegendLayout layout;
  if (legend_.empty()) return layout;
  const double font = 14.0 * ui_, row = 20.0 * ui_, pad = 8.0 * ui_;
  const double swatch = 28.0 * ui_, gap = 8.0 * ui_;
  std::vector<double> entry_w;
  double max_entry_w = 0;
  for (const LegendEntry& e : legend_) {
    entry_w.push_back(swatch + gap + 0.6 * font * CodePoints(e.label));
    max_entry_w = std::max(max_entry_w, entry_w.back());
  }

  // Inside the plot: the first of nine places (corners first, as
  // matplotlib's "best") that no drawn geometry touches.
  const double box_w = 2 * pad + max_entry_w;
  const double box_h = 2 * pad + row * legend_.size();
  const double inset = 8.0 * ui_;
  if (box_w + 2 * inset <= plot_width_ && box_h + 2 * inset <= plot_height_) {
    const double xs[3] = {plot_left_ + plot_width_ - inset - box_w,
                          plot_left_ + inset,
                          plot_left_ + 0.5 * (plot_width_ - box_w)};
    const double ys[3] = {plot_top_ + inset,
                          plot_top_ + plot_height_ - inset - box_h,
                          plot_top_ + 0.5 * (plot_height_ - box_h)};
    // (x, y) index pairs: TR, TL, BR, BL, top, bottom, right, left, centre.
    const int order[9][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {2, 0},
                             {2, 1}, {0, 2}, {1, 2}, {2, 2}};
    for (const auto& xy : order) {
      const double x = xs[xy[0]], y = ys[xy[1]];
      if (OccupancyOfBox(x, y, x + box_w, y + box_h) == 0) {
        layout.box_x = x;
        layout.box_y = y;
        layout.box_w = box_w;
        layout.box_h = box_h;
        for (size_t i = 0; i < legend_.size(); ++i) {
          layout.anchors.emplace_back(x + pad, y + pad + row * (i + 0.5));
        }
        return layout;
      }
    }
  }

  // Everywhere crowded: entries flow in rows in a band below the scale bar.
  layout.inside = false;
  const double spacing = 20.0 * ui_;
  const double x0 = plot_left_ + pad, y0 = plot_top_ + plot_height_ + 38 * ui_;
  double x = x0, widest = 0;
  int rows = 1;
  for (size_t i = 0; i < legend_.size(); ++i) {
    if (x > x0 && x + entry_w[i] > plot_left_ + plot_width_ - pad) {
      x = x0;
      ++rows;
    }
    layout.anchors.emplace_back(x, y0 + pad + row * (rows - 0.5));
    widest = std::max(widest, x + entry_w[i] - x0);
    x += entry_w[i] + spacing;
  }
  layout.box_x = plot_left_;
  layout.box_y = y0;
  layout.box_w = widest + 2 * pad;
  layout.box_h = 2 * pad + row * rows;
  layout.extra_height =
      static_cast<int>(std::ceil(y0 + layout.box_h + 8.0 * ui_ - height_px_));
  return layout;
}

void SvgCanvas::RenderLegend(const LegendLayout& layout,
                             std::string* out) const {
  const double font = 14.0 * ui_, swatch = 28.0 * ui_, gap = 8.0 * ui_;
  *out += "<rect x=\"" + Number(layout.box_x) + "\" y=\"" +
          Number(layout.box_y) + "\" width=\"" + Number(layout.box_w) +
          "\" height=\"" + Number(layout.box_h) + "\" rx=\"" + Number(4 * ui_) +
          "\" fill=\"white\" fill-opacity=\"0.88\" stroke=\"#999\" "
          "stroke-width=\"" +
          Number(ui_) + "\"/>\n";
  for (size_t i = 0; i < legend_.size(); ++i) {
    const LegendEntry& e = legend_[i];
    const double cy = layout.anchors[i].y();
    const double sx0 = layout.anchors[i].x(), sx1 = sx0 + swatch;
    const std::string colour = XmlEscape(e.colour);
    switch (e.symbol) {
      case LegendSymbol::kDot:
        *out += "<circle cx=\"" + Number(0.5 * (sx0 + sx1)) + "\" cy=\"" +
                Number(cy) + "\" r=\"" + Number(4.5 * ui_) + "\" fill=\"" +
                colour + "\"/>\n";
        break;
      case LegendSymbol::kEllipse:
        *out += "<ellipse cx=\"" + Number(0.5 * (sx0 + sx1)) + "\" cy=\"" +
                Number(cy) + "\" rx=\"" + Number(11 * ui_) + "\" ry=\"" +
                Number(6 * ui_) + "\" fill=\"" + colour +
                "\" fill-opacity=\"0.12\" stroke=\"" + colour +
                "\" stroke-width=\"" + Number(1.5 * ui_) + "\"/>\n";
        break;
      default:
        *out += "<line x1=\"" + Number(sx0) + "\" y1=\"" + Number(cy) +
                "\" x2=\"" + Number(sx1) + "\" y2=\"" + Number(cy) +
                "\" stroke=\"" + colour + "\" stroke-width=\"" +
                Number(3 * ui_) + "\"" +
                (e.symbol == LegendSymbol::kDashedLine
                     ? " stroke-dasharray=\"" + Number(5 * ui_) + "," +
                           Number(3 * ui_) + "\""
                     : std::string()) +
                "/>\n";
    }
    AppendText(sx1 + gap, cy + 0.35 * font, e.label, font, "#222",
               TextAnchor::kStart, "", out);
  }
}

int SvgCanvas::height_px() const {
  return height_px_ + LayoutLegend().extra_height;
}

std::string SvgCanvas::ToString() const {
  const std::string w = std::to_string(width_px_);
  const std::string h = std::to_string(height_px());
  std::string out;
  out.reserve(body_.size() + 4096);
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + w +
         "\" height=\"" + h + "\" viewBox=\"0 0 " + w + " " + h +
         "\" font-family=\"DejaVu Sans, Arial, Helvetica, sans-serif\">\n";
  out += "<rect width=\"" + w + "\" height=\"" + h + "\" fill=\"white\"/>\n";
  const std::string plot_rect = "x=\"" + Number(plot_left_) + "\" y=\"" +
                                Number(plot_top_) + "\" width=\"" +
                                Number(plot_width_) + "\" height=\"" +
                                Number(plot_height_) + "\"";
  // Geometry stays inside the plot area so that nothing runs over the title
  // or the scale bar.
  out += "<defs><clipPath id=\"plot\"><rect " + plot_rect +
         "/></clipPath></defs>\n";
  out += "<rect " + plot_rect + " fill=\"none\" stroke=\"#d0d0d0\"/>\n";
  out += "<g clip-path=\"url(#plot)\">\n";
  out += body_;
  out += "</g>\n";
  RenderDecorations(&out);
  out += "</svg>\n";
  return out;
}

Status SvgCanvas::Write(const std::string& path) const {
  return WriteTextFile(path, ToString(), "SVG");
}

}  // namespace splam
