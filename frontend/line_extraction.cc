#include "frontend/line_extraction.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "factors/angle.h"
#include "factors/chi_square.h"
#include "factors/line_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

bool Finite(double v) { return std::isfinite(v); }

struct Span {
  int first;
  int last;
  int run = 0;  // spans of one run of returns (no jump between them)
};

// Splits [first, last] at the point farthest from the chord (recursive on an
// explicit stack, so a long run cannot overflow the call stack).
void Split(const std::vector<Eigen::Vector2d>& points, int first, int last,
           double threshold, std::vector<Span>* out) {
  const int run = out->empty() ? 0 : out->back().run + 1;
  std::vector<Span> stack{{first, last, run}};
  std::vector<Span> done;
  while (!stack.empty()) {
    const Span s = stack.back();
    stack.pop_back();
    if (s.last - s.first < 2) {
      done.push_back(s);
      continue;
    }
    const Eigen::Vector2d a = points[s.first];
    const Eigen::Vector2d chord = points[s.last] - a;
    const double length = chord.norm();
    int worst = -1;
    double worst_distance = threshold;
    for (int i = s.first + 1; i < s.last; ++i) {
      const Eigen::Vector2d v = points[i] - a;
      const double dist =
          length > 1e-12 ? std::abs(chord(0) * v(1) - chord(1) * v(0)) / length
                         : v.norm();
      if (dist > worst_distance) {
        worst_distance = dist;
        worst = i;
      }
    }
    if (worst < 0) {
      done.push_back(s);
      continue;
    }
    // Later spans first on the stack so `done` comes out in scan order after
    // the final sort.
    stack.push_back({worst, s.last, run});
    stack.push_back({s.first, worst, run});
  }
  std::sort(done.begin(), done.end(),
            [](const Span& x, const Span& y) { return x.first < y.first; });
  out->insert(out->end(), done.begin(), done.end());
}

// Per-scan trigonometry, computed once: cos/sin of every bearing, the points
// and which beams are returns.
struct ScanCache {
  explicit ScanCache(const LaserScan& scan) : scan(scan) {
    const int n = scan.size();
    cos_b.resize(n);
    sin_b.resize(n);
    points.resize(n);
    valid.resize(n);
    for (int i = 0; i < n; ++i) {
      cos_b[i] = std::cos(scan.bearings_rad[i]);
      sin_b[i] = std::sin(scan.bearings_rad[i]);
      valid[i] = scan.IsReturn(i);
      points[i] = valid[i] ? Eigen::Vector2d(scan.ranges_m[i] * cos_b[i],
                                             scan.ranges_m[i] * sin_b[i])
                           : Eigen::Vector2d::Zero();
    }
  }
  const LaserScan& scan;
  std::vector<double> cos_b, sin_b;
  std::vector<Eigen::Vector2d> points;
  std::vector<char> valid;
};

bool FitCached(const ScanCache& cache, int first, int last,
               const LineExtractionOptions& options, LineObservation* line);

// A symmetric 2x2 information matrix whose inverse is numerically reliable:
// finite, positive eigenvalues with a ratio of at least
// kMinReciprocalCondition. Points that share a bearing (coincident points, or
// two beams of equal bearing) give a rank-one J^T J whose determinant can
// still come out positive by rounding.
constexpr double kMinReciprocalCondition = 1e-12;

bool IsWellConditioned(const Eigen::Matrix2d& information) {
  if (!information.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(
      information, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success) return false;
  const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(1);
  return lo > 0 && std::isfinite(hi) && lo >= kMinReciprocalCondition * hi;
}

// Symmetric (to rounding) positive definite with a finite Cholesky factor
// (Eigen's LLT reports Success on a NaN pivot).
bool IsPositiveDefinite(const Eigen::Matrix2d& m) {
  if (!m.allFinite()) return false;
  const Eigen::Matrix2d sym = 0.5 * (m + m.transpose());
  const Eigen::LLT<Eigen::Matrix2d> llt(sym);
  return llt.info() == Eigen::Success &&
         Eigen::Matrix2d(llt.matrixL()).allFinite() && sym.determinant() > 0;
}

}  // namespace

bool LineExtractionOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (!(Finite(sigma_range_m) && sigma_range_m > 0)) {
    os << "sigma_range_m must be positive, got " << sigma_range_m;
  } else if (min_points < 2) {
    os << "min_points must be >= 2, got " << min_points;
  } else if (!(Finite(min_length_m) && min_length_m >= 0)) {
    os << "min_length_m must be >= 0, got " << min_length_m;
  } else if (!(Finite(split_distance_m) && split_distance_m > 0)) {
    os << "split_distance_m must be positive, got " << split_distance_m;
  } else if (!(Finite(max_point_gap_m) && max_point_gap_m > 0 &&
               Finite(gap_range_factor) && gap_range_factor >= 0)) {
    os << "max_point_gap_m must be positive and gap_range_factor >= 0";
  } else if (!(merge_chi2_probability > 0 && merge_chi2_probability < 1)) {
    os << "merge_chi2_probability must be in (0, 1), got "
       << merge_chi2_probability;
  } else if (!(Finite(max_rms_sigma) && max_rms_sigma > 0)) {
    os << "max_rms_sigma must be positive, got " << max_rms_sigma;
  } else if (!(max_incidence_rad > 0 && max_incidence_rad < 0.5 * kPi)) {
    os << "max_incidence_rad must be in (0, pi/2), got " << max_incidence_rad;
  } else if (gauss_newton_iterations < 0 || gauss_newton_iterations > 50) {
    os << "gauss_newton_iterations must be in [0, 50], got "
       << gauss_newton_iterations;
  } else {
    return true;
  }
  if (error != nullptr) *error = "LineExtractionOptions: " + os.str();
  return false;
}

bool FitLine(const LaserScan& scan, int first, int last,
             const LineExtractionOptions& options, LineObservation* line) {
  if (first < 0 || last >= scan.size() || first > last ||
      scan.bearings_rad.size() != scan.ranges_m.size()) {
    return false;
  }
  return FitCached(ScanCache(scan), first, last, options, line);
}

namespace {

bool FitCached(const ScanCache& cache, int first, int last,
               const LineExtractionOptions& options, LineObservation* line) {
  const LaserScan& scan = cache.scan;
  // Total least squares for the starting point.
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  int n = 0;
  int first_return = -1, last_return = -1;
  for (int i = first; i <= last; ++i) {
    if (!cache.valid[i]) continue;
    sum += cache.points[i];
    ++n;
    if (first_return < 0) first_return = i;
    last_return = i;
  }
  if (n < 2) return false;
  const Eigen::Vector2d centroid = sum / n;
  // The sums below are plain scalars rather than Eigen 2x2 updates: the
  // same arithmetic, but the per-point loops stay cheap when the code is
  // built without inlining (the fuzz build's coverage instrumentation).
  double sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (int i = first_return; i <= last_return; ++i) {
    if (!cache.valid[i]) continue;
    const double vx = cache.points[i](0) - centroid(0);
    const double vy = cache.points[i](1) - centroid(1);
    sxx += vx * vx;
    sxy += vx * vy;
    syy += vy * vy;
  }
  // Normal = eigenvector of the smallest eigenvalue of the 2x2 scatter:
  // the line direction phi satisfies tan(2 phi) = 2 sxy / (sxx - syy).
  const double phi = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  double alpha = phi + 0.5 * kPi;
  double d = centroid(0) * std::cos(alpha) + centroid(1) * std::sin(alpha);
  if (d < 0) {
    d = -d;
    alpha += kPi;
  }
  alpha = WrapAngle(alpha);

  // Gauss-Newton on r_l = d / cos(alpha - theta_l) (eq. 5.14).
  const double inv_var = 1.0 / (options.sigma_range_m * options.sigma_range_m);
  Eigen::Matrix2d jtj = Eigen::Matrix2d::Zero();
  double sse = 0.0;
  int used = 0;
  const double min_cos = std::cos(options.max_incidence_rad);
  for (int it = 0; it <= options.gauss_newton_iterations; ++it) {
    double j00 = 0.0, j01 = 0.0, j11 = 0.0, r0 = 0.0, r1 = 0.0;
    sse = 0.0;
    used = 0;
    const double ca = std::cos(alpha), sa = std::sin(alpha);
    for (int i = first_return; i <= last_return; ++i) {
      if (!cache.valid[i]) continue;
      // cos and sin of (alpha - theta_i).
      const double c = ca * cache.cos_b[i] + sa * cache.sin_b[i];
      // Beams at grazing incidence carry little information and make the
      // range model strongly non-linear: they are left out of the fit.
      if (c < min_cos) continue;
      ++used;
      const double s = sa * cache.cos_b[i] - ca * cache.sin_b[i];
      const double predicted = d / c;
      const double r = scan.ranges_m[i] - predicted;
      // d r_hat / d (alpha, d).
      const double ja = d * s / (c * c), jd = 1.0 / c;
      j00 += ja * ja;
      j01 += ja * jd;
      j11 += jd * jd;
      r0 += ja * r;
      r1 += jd * r;
      sse += r * r;
    }
    jtj << j00, j01, j01, j11;
    const Eigen::Vector2d jtr(r0, r1);
    if (used < 2) return false;
    if (it == options.gauss_newton_iterations) break;
    const Eigen::Vector2d delta = jtj.ldlt().solve(jtr);
    if (!delta.allFinite()) return false;
    alpha = WrapAngle(alpha + delta(0));
    d += delta(1);
    if (d <= 0) return false;
  }
  const Eigen::Matrix2d information = inv_var * jtj;  // eq. 5.16
  if (!IsWellConditioned(information)) return false;
  const Eigen::Matrix2d covariance = information.inverse();  // eq. 5.18
  if (!IsPositiveDefinite(covariance)) return false;

  const Eigen::Vector2d normal(std::cos(alpha), std::sin(alpha));
  auto project = [&](const Eigen::Vector2d& p) {
    return p + (d - normal.dot(p)) * normal;
  };
  line->line = Eigen::Vector2d(alpha, d);
  line->covariance = 0.5 * (covariance + covariance.transpose());
  line->endpoint_a = project(cache.points[first_return]);
  line->endpoint_b = project(cache.points[last_return]);
  line->first_beam = first_return;
  line->last_beam = last_return;
  line->num_points = used;
  line->rms_residual_m = std::sqrt(sse / used);
  return true;
}

}  // namespace

Eigen::Matrix2d WallDeviationCovariance(const Eigen::Vector2d& line,
                                        const Eigen::Vector2d& endpoint_a,
                                        const Eigen::Vector2d& endpoint_b,
                                        double sigma_wall_m) {
  const Eigen::Vector2d direction(-std::sin(line(0)), std::cos(line(0)));
  const double ta = direction.dot(endpoint_a), tb = direction.dot(endpoint_b);
  double length = tb - ta;
  if (std::abs(length) < 1e-3) length = length < 0 ? -1e-3 : 1e-3;
  Eigen::Matrix2d j;
  j << 1.0 / length, -1.0 / length, tb / length, -ta / length;
  return sigma_wall_m * sigma_wall_m * j * j.transpose();
}

LineObservation SensorToRobot(const LineObservation& in_sensor,
                              const Eigen::Vector3d& T_robot_sensor) {
  LineObservation out = in_sensor;
  const double alpha = in_sensor.line(0) + T_robot_sensor(2);
  const double d_raw = in_sensor.line(1) + T_robot_sensor(0) * std::cos(alpha) +
                       T_robot_sensor(1) * std::sin(alpha);
  // Jacobian of LineToWorld w.r.t. the sensor-frame line (before the flip).
  Eigen::Matrix2d j;
  j << 1.0, 0.0,
      -T_robot_sensor(0) * std::sin(alpha) +
          T_robot_sensor(1) * std::cos(alpha),
      1.0;
  if (d_raw < 0) j.row(1) *= -1.0;
  out.line = LineToWorld<double>(T_robot_sensor, in_sensor.line);
  out.covariance = j * in_sensor.covariance * j.transpose();
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose()).eval();
  out.endpoint_a = TransformPoint<double>(T_robot_sensor, in_sensor.endpoint_a);
  out.endpoint_b = TransformPoint<double>(T_robot_sensor, in_sensor.endpoint_b);
  return out;
}

Status ExtractLines(const LaserScan& scan, const LineExtractionOptions& options,
                    std::vector<LineObservation>* lines) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  if (lines == nullptr) return Status::Error("ExtractLines: null output");
  if (scan.bearings_rad.size() != scan.ranges_m.size()) {
    return Status::Error(
        "ExtractLines: scan has " + std::to_string(scan.bearings_rad.size()) +
        " bearings but " + std::to_string(scan.ranges_m.size()) + " ranges");
  }
  lines->clear();
  const int n = scan.size();
  if (n < 2) return Status::Ok();
  const ScanCache cache(scan);
  const std::vector<Eigen::Vector2d>& points = cache.points;
  // 1. runs of returns without jumps.
  std::vector<Span> spans;
  int start = -1;
  for (int i = 0; i <= n; ++i) {
    bool breaks = i == n || !cache.valid[i];
    if (!breaks && start >= 0) {
      const double step =
          std::abs(scan.bearings_rad[i] - scan.bearings_rad[i - 1]);
      const double gap =
          std::max(options.max_point_gap_m,
                   options.gap_range_factor * scan.ranges_m[i] * step);
      if ((points[i] - points[i - 1]).norm() > gap) {
        Split(points, start, i - 1, options.split_distance_m, &spans);
        start = i;
        continue;
      }
    }
    if (breaks) {
      if (start >= 0)
        Split(points, start, i - 1, options.split_distance_m, &spans);
      start = -1;
    } else if (start < 0) {
      start = i;
    }
  }
  // 3. fit every span with enough points.
  struct Fitted {
    Span span;
    LineObservation obs;
  };
  std::vector<Fitted> fitted;
  fitted.reserve(spans.size());
  for (const Span& s : spans) {
    if (s.last - s.first + 1 < std::max(2, options.min_points / 2)) continue;
    Fitted f{s, {}};
    if (FitCached(cache, s.first, s.last, options, &f.obs)) fitted.push_back(f);
  }
  // 4. merge neighbours in one run whose lines agree (a span too short to
  // fit between them does not stop the merge).
  const double gate = ChiSquareQuantile(options.merge_chi2_probability, 2.0);
  std::vector<Fitted> merged;
  merged.reserve(fitted.size());
  for (Fitted& f : fitted) {
    if (!merged.empty()) {
      Fitted& prev = merged.back();
      if (f.span.run == prev.span.run) {
        Eigen::Vector2d diff = f.obs.line - prev.obs.line;
        diff(0) = WrapAngle(diff(0));
        const Eigen::Matrix2d s = f.obs.covariance + prev.obs.covariance;
        if (diff.dot(s.ldlt().solve(diff)) < gate) {
          Fitted joint{{prev.span.first, f.span.last, f.span.run}, {}};
          if (FitCached(cache, joint.span.first, joint.span.last, options,
                        &joint.obs) &&
              joint.obs.rms_residual_m <=
                  options.max_rms_sigma * options.sigma_range_m) {
            prev = joint;
            continue;
          }
        }
      }
    }
    merged.push_back(f);
  }
  // 4b. corners: a short span between two neighbours of its run whose points
  // the neighbours' lines explain (a fragment cut out of a corner by noisy
  // chords) is dropped, and the points between neighbouring lines of a run go
  // to the line they fit best (the split index minimising the summed squared
  // distances), then both are refitted.
  auto distance = [&](const LineObservation& o, int i) {
    return std::abs(points[i](0) * std::cos(o.line(0)) +
                    points[i](1) * std::sin(o.line(0)) - o.line(1));
  };
  for (size_t k = 1; k + 1 < merged.size();) {
    const Fitted& a = merged[k - 1];
    const Fitted& f = merged[k];
    const Fitted& b = merged[k + 1];
    bool redundant = a.span.run == f.span.run && b.span.run == f.span.run;
    for (int i = f.span.first; redundant && i <= f.span.last; ++i) {
      redundant = std::min(distance(a.obs, i), distance(b.obs, i)) <
                  options.split_distance_m;
    }
    if (redundant) {
      merged.erase(merged.begin() + k);
    } else {
      ++k;
    }
  }
  for (size_t k = 1; k < merged.size(); ++k) {
    Fitted& a = merged[k - 1];
    Fitted& b = merged[k];
    if (a.span.run != b.span.run) continue;
    const int lo = a.span.first, hi = b.span.last;
    // cost(split) = sum_{i <= split} dA^2 + sum_{i > split} dB^2.
    double cost = 0;
    for (int i = lo + 1; i <= hi; ++i) cost += std::pow(distance(b.obs, i), 2);
    cost += std::pow(distance(a.obs, lo), 2);
    double best = cost;
    int best_split = lo;
    for (int split = lo + 1; split < hi; ++split) {
      cost += std::pow(distance(a.obs, split), 2) -
              std::pow(distance(b.obs, split), 2);
      if (cost < best) {
        best = cost;
        best_split = split;
      }
    }
    if (best_split == a.span.last && best_split + 1 == b.span.first) continue;
    Fitted na{{lo, best_split, a.span.run}, {}},
        nb{{best_split + 1, hi, a.span.run}, {}};
    if (FitCached(cache, na.span.first, na.span.last, options, &na.obs) &&
        FitCached(cache, nb.span.first, nb.span.last, options, &nb.obs)) {
      a = na;
      b = nb;
    }
  }
  // 4c. trim end points that do not fit their line (a corner point shared
  // with the neighbouring wall, the edge of a door jamb): beyond 3 sigma_r.
  for (Fitted& f : merged) {
    for (int pass = 0; pass < 6; ++pass) {
      Span span = f.span;
      const double limit = 3.0 * options.sigma_range_m;
      while (span.last > span.first && (!cache.valid[span.first] ||
                                        distance(f.obs, span.first) > limit)) {
        ++span.first;
      }
      while (span.last > span.first &&
             (!cache.valid[span.last] || distance(f.obs, span.last) > limit)) {
        --span.last;
      }
      if (span.first == f.span.first && span.last == f.span.last) break;
      Fitted trimmed{span, {}};
      if (span.last - span.first + 1 < 2 ||
          !FitCached(cache, span.first, span.last, options, &trimmed.obs)) {
        break;
      }
      f = trimmed;
    }
  }
  // 5. keep the good ones: enough points, long enough, a small RMS residual,
  // both end beams within 3 sigma_r of the line (step 4c can leave one off
  // when its refit fails or it runs out of passes) and a positive definite
  // covariance in the robot frame.
  const bool offset = !scan.T_robot_sensor.isZero(0.0);
  const double end_limit = 3.0 * options.sigma_range_m;
  for (const Fitted& f : merged) {
    const LineObservation& o = f.obs;
    if (o.num_points < options.min_points ||
        o.length() < options.min_length_m ||
        o.rms_residual_m > options.max_rms_sigma * options.sigma_range_m ||
        !(distance(o, o.first_beam) <= end_limit) ||
        !(distance(o, o.last_beam) <= end_limit)) {
      continue;
    }
    const LineObservation robot =
        offset ? SensorToRobot(o, scan.T_robot_sensor) : o;
    if (!IsPositiveDefinite(robot.covariance)) continue;
    lines->push_back(robot);
  }
  return Status::Ok();
}

}  // namespace splam
