#include "frontend/scan_matcher.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "factors/angle.h"
#include "factors/chi_square.h"
#include "factors/se2.h"

namespace splam {
namespace {

// One scan's returns in its robot frame with their local lines.
struct PreparedScan {
  std::vector<Eigen::Vector2d> point;      // robot frame [m]
  std::vector<Eigen::Vector2d> direction;  // unit beam direction, robot frame
  std::vector<Eigen::Vector2d> normal;     // towards the sensor
  std::vector<Eigen::Vector2d> centroid;
  std::vector<int> lo, hi;     // neighbourhood [lo, hi] in point indices
  std::vector<double> sum_s2;  // sum of squared along-line offsets
  std::vector<char> has_line;
  int usable = 0;
};

PreparedScan Prepare(const LaserScan& scan, const ScanMatcherOptions& o) {
  PreparedScan p;
  const Eigen::Matrix2d R_rs = Rotation2(scan.T_robot_sensor(2));
  const Eigen::Vector2d sensor = scan.T_robot_sensor.head<2>();
  std::vector<int> beam;
  for (int i = 0; i < scan.size(); ++i) {
    // Ranges beyond 1e6 m (possible with max_range_m = inf) are not laser
    // returns and would overflow the grid's extent.
    if (!scan.IsReturn(i) || !(scan.ranges_m[i] < 1e6)) continue;
    const Eigen::Vector2d u =
        R_rs * Eigen::Vector2d(std::cos(scan.bearings_rad[i]),
                               std::sin(scan.bearings_rad[i]));
    p.point.push_back(sensor + scan.ranges_m[i] * u);
    p.direction.push_back(u);
    beam.push_back(i);
  }
  const int n = static_cast<int>(p.point.size());
  p.normal.assign(n, Eigen::Vector2d::Zero());
  p.centroid.assign(n, Eigen::Vector2d::Zero());
  p.lo.assign(n, 0);
  p.hi.assign(n, 0);
  p.sum_s2.assign(n, 0.0);
  p.has_line.assign(n, 0);
  const double gap2 = o.max_neighbour_gap_m * o.max_neighbour_gap_m;
  const double radius2 = o.neighbourhood_radius_m * o.neighbourhood_radius_m;
  // m joins k's neighbourhood through its neighbour `via`.
  auto joins = [&](int m, int via, int k) {
    return std::abs(beam[m] - beam[via]) <= 2 &&
           (p.point[m] - p.point[via]).squaredNorm() < gap2 &&
           (p.point[m] - p.point[k]).squaredNorm() < radius2;
  };
  for (int k = 0; k < n; ++k) {
    int lo = k, hi = k;
    while (k - lo < o.normal_half_window && lo > 0 && joins(lo - 1, lo, k))
      --lo;
    while (hi - k < o.normal_half_window && hi + 1 < n && joins(hi + 1, hi, k))
      ++hi;
    const int m = hi - lo + 1;
    if (m < 3) continue;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int j = lo; j <= hi; ++j) c += p.point[j];
    c /= m;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int j = lo; j <= hi; ++j) {
      const Eigen::Vector2d d = p.point[j] - c;
      cov += d * d.transpose();
    }
    cov /= m;
    // Closed-form 2x2 eigen-decomposition (Eigen's iterative solver was most
    // of the matcher's time).
    const double half_trace = 0.5 * (cov(0, 0) + cov(1, 1));
    const double half_diff = 0.5 * (cov(0, 0) - cov(1, 1));
    const double root = std::hypot(half_diff, cov(0, 1));
    const double lmin = std::max(0.0, half_trace - root);
    const double lmax = half_trace + root;
    if (!(lmax > 0) || std::sqrt(lmin) > o.max_normal_rms_m ||
        lmin > 0.09 * lmax) {
      continue;
    }
    // The major axis is at 0.5 atan2(2 c01, c00 - c11); the normal is
    // perpendicular to it.
    const double major = 0.5 * std::atan2(2.0 * cov(0, 1), 2.0 * half_diff);
    Eigen::Vector2d nrm(-std::sin(major), std::cos(major));
    if (nrm.dot(sensor - c) < 0) nrm = -nrm;
    const Eigen::Vector2d t(-nrm(1), nrm(0));
    double s2 = 0;
    for (int j = lo; j <= hi; ++j) {
      const double s = t.dot(p.point[j] - c);
      s2 += s * s;
    }
    if (!(s2 > 0)) continue;
    p.normal[k] = nrm;
    p.centroid[k] = c;
    p.lo[k] = lo;
    p.hi[k] = hi;
    p.sum_s2[k] = s2;
    p.has_line[k] = 1;
    ++p.usable;
  }
  return p;
}

// Uniform grid over the usable points of one scan; a query searches the
// cells within ceil(gate / cell) of its own cell.
class PointGrid {
 public:
  PointGrid(const PreparedScan& scan, double cell) : scan_(scan), cell_(cell) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    for (size_t k = 0; k < scan.point.size(); ++k) {
      if (!scan.has_line[k]) continue;
      lo = lo.cwiseMin(scan.point[k]);
      hi = hi.cwiseMax(scan.point[k]);
    }
    if (!(lo(0) <= hi(0))) return;
    // Keep the grid at most ~1e6 cells (far returns of real logs).
    const Eigen::Vector2d extent = hi - lo;
    while ((extent(0) / cell_ + 1) * (extent(1) / cell_ + 1) > 1e6) cell_ *= 2;
    origin_ = lo;
    nx_ = static_cast<int>(extent(0) / cell_) + 1;
    ny_ = static_cast<int>(extent(1) / cell_) + 1;
    start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
    std::vector<int> cell_of(scan.point.size(), -1);
    for (size_t k = 0; k < scan.point.size(); ++k) {
      if (!scan.has_line[k]) continue;
      cell_of[k] = Cell(scan.point[k]);
      ++start_[cell_of[k] + 1];
    }
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(start_.back());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t k = 0; k < scan.point.size(); ++k) {
      if (cell_of[k] >= 0) items_[fill[cell_of[k]]++] = static_cast<int>(k);
    }
  }

  // The nearest usable point within `gate` of q, or -1.
  int Nearest(const Eigen::Vector2d& q, double gate) const {
    if (nx_ == 0) return -1;
    const double fx = (q(0) - origin_(0)) / cell_;
    const double fy = (q(1) - origin_(1)) / cell_;
    const double margin = gate / cell_ + 1.0;
    if (!(fx > -margin && fy > -margin && fx < nx_ + margin &&
          fy < ny_ + margin)) {
      return -1;
    }
    const int cx = static_cast<int>(std::floor(fx));
    const int cy = static_cast<int>(std::floor(fy));
    const int reach = static_cast<int>(std::ceil(gate / cell_));
    int best = -1;
    double best_d2 = gate * gate;
    for (int y = std::max(0, cy - reach); y <= std::min(ny_ - 1, cy + reach);
         ++y) {
      for (int x = std::max(0, cx - reach); x <= std::min(nx_ - 1, cx + reach);
           ++x) {
        const int c = y * nx_ + x;
        for (int i = start_[c]; i < start_[c + 1]; ++i) {
          const double d2 = (scan_.point[items_[i]] - q).squaredNorm();
          if (d2 < best_d2) best_d2 = d2, best = items_[i];
        }
      }
    }
    return best;
  }

 private:
  int Cell(const Eigen::Vector2d& p) const {
    const int x =
        std::min(nx_ - 1, static_cast<int>((p(0) - origin_(0)) / cell_));
    const int y =
        std::min(ny_ - 1, static_cast<int>((p(1) - origin_(1)) / cell_));
    return y * nx_ + x;
  }

  const PreparedScan& scan_;
  double cell_;
  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();
  int nx_ = 0, ny_ = 0;
  std::vector<int> start_, items_;
};

struct Correspondence {
  int b;  // point of scan b
  int a;  // point of scan a (its local line)
  double residual;
};

// The correspondences of b's usable points at T_a_b within `gate`, trimmed.
void Associate(const PreparedScan& a, const PreparedScan& b,
               const PointGrid& grid, const Eigen::Vector3d& T_a_b, double gate,
               const ScanMatcherOptions& o, std::vector<Correspondence>* out) {
  out->clear();
  const Eigen::Matrix2d R = Rotation2(T_a_b(2));
  const Eigen::Vector2d t = T_a_b.head<2>();
  const double cos_max = std::cos(o.max_normal_angle_rad);
  for (size_t i = 0; i < b.point.size(); ++i) {
    if (!b.has_line[i]) continue;
    const Eigen::Vector2d q = R * b.point[i] + t;
    const int j = grid.Nearest(q, gate);
    if (j < 0) continue;
    if ((R * b.normal[i]).dot(a.normal[j]) < cos_max) continue;
    out->push_back(
        {static_cast<int>(i), j, a.normal[j].dot(q - a.centroid[j])});
  }
  if (out->empty()) return;
  std::vector<double> abs_r(out->size());
  for (size_t k = 0; k < out->size(); ++k)
    abs_r[k] = std::abs((*out)[k].residual);
  std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2,
                   abs_r.end());
  const double scale =
      std::max(o.sigma_range_m, 1.4826 * abs_r[abs_r.size() / 2]);
  const double limit = o.trim_sigmas * scale;
  out->erase(std::remove_if(out->begin(), out->end(),
                            [&](const Correspondence& c) {
                              return std::abs(c.residual) > limit;
                            }),
             out->end());
}

// d r / d (x, y, theta) of one correspondence at T_a_b.
Eigen::Vector3d Jacobian(const PreparedScan& a, const PreparedScan& b,
                         const Correspondence& c, const Eigen::Vector3d& x) {
  Eigen::Vector3d J;
  PointToLineResidual(a.normal[c.a], a.centroid[c.a], b.point[c.b], x, &J);
  return J;
}

}  // namespace

double PointToLineResidual(const Eigen::Vector2d& normal_a,
                           const Eigen::Vector2d& centroid_a,
                           const Eigen::Vector2d& p_b,
                           const Eigen::Vector3d& T_a_b,
                           Eigen::Vector3d* d_r_d_T_a_b) {
  const Eigen::Matrix2d R = Rotation2(T_a_b(2));
  const Eigen::Vector2d q = R * p_b + T_a_b.head<2>();
  if (d_r_d_T_a_b != nullptr) {
    const Eigen::Vector2d dq_dtheta = R * Eigen::Vector2d(-p_b(1), p_b(0));
    *d_r_d_T_a_b =
        Eigen::Vector3d(normal_a(0), normal_a(1), normal_a.dot(dq_dtheta));
  }
  return normal_a.dot(q - centroid_a);
}

bool ScanMatcherOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error != nullptr) *error = "ScanMatcherOptions: " + m;
    return false;
  };
  if (!(sigma_range_m > 0)) return fail("sigma_range_m must be positive");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (!(min_correspondence_m > 0) ||
      !(max_correspondence_m >= min_correspondence_m) ||
      !std::isfinite(max_correspondence_m)) {
    return fail("need 0 < min_correspondence_m <= max_correspondence_m");
  }
  if (!(trim_sigmas > 0)) return fail("trim_sigmas must be positive");
  if (normal_half_window < 1) return fail("normal_half_window must be >= 1");
  if (!(neighbourhood_radius_m > 0)) {
    return fail("neighbourhood_radius_m must be positive");
  }
  if (!(max_neighbour_gap_m > 0) || !(max_normal_rms_m > 0)) {
    return fail("max_neighbour_gap_m and max_normal_rms_m must be positive");
  }
  if (!(max_normal_angle_rad > 0 && max_normal_angle_rad <= kPi)) {
    return fail("max_normal_angle_rad must be in (0, pi]");
  }
  if (freeze_after_iterations < 1) {
    return fail("freeze_after_iterations must be >= 1");
  }
  if (min_correspondences < 3) return fail("min_correspondences must be >= 3");
  if (!(min_inlier_fraction >= 0 && min_inlier_fraction <= 1)) {
    return fail("min_inlier_fraction must be in [0, 1]");
  }
  if (!(min_normalized_eigenvalue >= 0 && min_normalized_eigenvalue < 1)) {
    return fail("min_normalized_eigenvalue must be in [0, 1)");
  }
  if (!(degenerate_slide_sigma_m >= 0) ||
      !std::isfinite(degenerate_slide_sigma_m)) {
    return fail("degenerate_slide_sigma_m must be finite and >= 0");
  }
  if (!(convergence_sigmas > 0)) {
    return fail("convergence_sigmas must be positive");
  }
  if (!(extra_sigma_translation_m >= 0) || !(extra_sigma_rotation_rad >= 0) ||
      !std::isfinite(extra_sigma_translation_m) ||
      !std::isfinite(extra_sigma_rotation_rad)) {
    return fail("extra sigmas must be finite and >= 0");
  }
  return true;
}

const char* ToString(ScanMatchOutcome outcome) {
  switch (outcome) {
    case ScanMatchOutcome::kMatched:
      return "matched";
    case ScanMatchOutcome::kTooFewPoints:
      return "too_few_points";
    case ScanMatchOutcome::kPoorOverlap:
      return "poor_overlap";
    case ScanMatchOutcome::kNotConverged:
      return "not_converged";
    case ScanMatchOutcome::kDegenerate:
      return "degenerate";
  }
  return "unknown";
}

namespace {

Status CheckScan(const LaserScan& scan, const std::string& what) {
  if (scan.ranges_m.empty()) return Status::Error(what + " is empty");
  if (scan.bearings_rad.size() != scan.ranges_m.size()) {
    return Status::Error(
        what + " has " + std::to_string(scan.bearings_rad.size()) +
        " bearings but " + std::to_string(scan.ranges_m.size()) + " ranges");
  }
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    if (!std::isfinite(scan.bearings_rad[i]) || std::isnan(scan.ranges_m[i])) {
      return Status::Error(what + " beam " + std::to_string(i) +
                           " has a NaN or infinite bearing or a NaN range");
    }
  }
  if (!scan.T_robot_sensor.allFinite() || std::isnan(scan.min_range_m) ||
      std::isnan(scan.max_range_m)) {
    return Status::Error(what + " has a non-finite sensor pose or range limit");
  }
  return Status::Ok();
}

}  // namespace

Status CheckMatchInputs(const LaserScan& scan_a, const LaserScan& scan_b,
                        const Eigen::Vector3d& T_a_b_guess,
                        const std::string& who) {
  Status s = CheckScan(scan_a, who + ": scan a");
  if (!s.ok()) return s;
  s = CheckScan(scan_b, who + ": scan b");
  if (!s.ok()) return s;
  if (!T_a_b_guess.allFinite()) {
    return Status::Error(who + ": the guess is not finite");
  }
  return Status::Ok();
}

Status MakeSubmapScan(const std::vector<LaserScan>& scans,
                      const std::vector<Eigen::Vector3d>& poses, int center,
                      int first, int last, LaserScan* out) {
  if (out == nullptr) return Status::Error("submap scan: null output");
  const int n = static_cast<int>(std::min(scans.size(), poses.size()));
  if (first < 0 || first > center || center > last || last >= n) {
    return Status::Error("submap scan: scans " + std::to_string(first) + ".." +
                         std::to_string(last) + " around " +
                         std::to_string(center) + " with " +
                         std::to_string(scans.size()) + " scans and " +
                         std::to_string(poses.size()) + " poses");
  }
  std::vector<int> order{center};
  for (int d = 1; center - d >= first || center + d <= last; ++d) {
    if (center - d >= first) order.push_back(center - d);
    if (center + d <= last) order.push_back(center + d);
  }
  LaserScan submap;
  double farthest = 0;
  for (const int j : order) {
    const std::string what = "submap scan: scan " + std::to_string(j);
    Status s = CheckScan(scans[j], what);
    if (!s.ok()) return s;
    if (!poses[j].allFinite() || !poses[center].allFinite()) {
      return Status::Error(what + " or the centre " + std::to_string(center) +
                           " has a non-finite pose");
    }
    const Eigen::Vector3d T_c_s = Compose<double>(
        Between<double>(poses[center], poses[j]), scans[j].T_robot_sensor);
    const Eigen::Matrix2d R = Rotation2(T_c_s(2));
    double bearing = 0;
    auto no_return = [&]() {
      submap.bearings_rad.push_back(bearing);
      submap.ranges_m.push_back(std::numeric_limits<double>::infinity());
    };
    if (j != center) {
      for (int g = 0; g < 3; ++g) no_return();
    }
    for (int i = 0; i < scans[j].size(); ++i) {
      if (!scans[j].IsReturn(i) || !(scans[j].ranges_m[i] < 1e6)) {
        no_return();
        continue;
      }
      const Eigen::Vector2d p = T_c_s.head<2>() + R * scans[j].Point(i);
      bearing = std::atan2(p(1), p(0));
      submap.bearings_rad.push_back(bearing);
      submap.ranges_m.push_back(p.norm());
      farthest = std::max(farthest, p.norm());
    }
  }
  submap.min_range_m = 0.0;
  submap.max_range_m = farthest + 1.0;
  *out = std::move(submap);
  return Status::Ok();
}

Status MatchScans(const LaserScan& scan_a, const LaserScan& scan_b,
                  const Eigen::Vector3d& T_a_b_guess,
                  const ScanMatcherOptions& options, ScanMatchResult* result) {
  if (result == nullptr) return Status::Error("scan matching: null result");
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  Status s = CheckMatchInputs(scan_a, scan_b, T_a_b_guess, "scan matching");
  if (!s.ok()) return s;
  *result = ScanMatchResult();
  result->T_a_b = T_a_b_guess;
  result->T_a_b(2) = WrapAngle(result->T_a_b(2));

  const PreparedScan a = Prepare(scan_a, options);
  const PreparedScan b = Prepare(scan_b, options);
  result->usable_points_b = b.usable;
  if (a.usable < options.min_correspondences ||
      b.usable < options.min_correspondences) {
    result->outcome = ScanMatchOutcome::kTooFewPoints;
    return Status::Ok();
  }
  const PointGrid grid(
      a, 0.5 * (options.min_correspondence_m + options.max_correspondence_m));

  Eigen::Vector3d x = result->T_a_b;
  double gate = options.max_correspondence_m;
  std::vector<Correspondence> corr;
  bool converged = false;
  int iteration = 0;
  // Residuals of the kept correspondences at the current x.
  auto refresh = [&]() {
    for (Correspondence& c : corr) {
      c.residual = PointToLineResidual(a.normal[c.a], a.centroid[c.a],
                                       b.point[c.b], x, nullptr);
    }
  };
  int at_smallest_gate = 0;
  for (; iteration < options.max_iterations && !converged; ++iteration) {
    // After freeze_after_iterations at the smallest gate the correspondences
    // are kept: the cycles of note (a) then end in a plain GN convergence.
    if (at_smallest_gate < options.freeze_after_iterations) {
      Associate(a, b, grid, x, gate, options, &corr);
    } else {
      refresh();
    }
    if (static_cast<int>(corr.size()) < options.min_correspondences) break;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (const Correspondence& c : corr) {
      const Eigen::Vector3d J = Jacobian(a, b, c, x);
      H += J * J.transpose();
      g += J * c.residual;
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Vector3d dx = -ldlt.solve(g);
    if (!dx.allFinite()) break;
    x += dx;
    x(2) = WrapAngle(x(2));
    // Converged: at the smallest gate, a step below convergence_sigmas of
    // the Hessian's own uncertainty (dx^T H dx / sigma_r^2, i.e. in sigmas
    // of sigma_r^2 H^-1). (a) A correspondence that flips in and out of the
    // gate makes GN cycle between two minima ~0.08 sigma apart (seen on
    // office scans), so an absolute threshold would never stop.
    const bool smallest_gate = gate <= options.min_correspondence_m;
    if (smallest_gate) ++at_smallest_gate;
    const double step2 =
        dx.dot(H * dx) / (options.sigma_range_m * options.sigma_range_m);
    converged = smallest_gate &&
                step2 < options.convergence_sigmas * options.convergence_sigmas;
    gate = std::max(options.min_correspondence_m, 0.7 * gate);
  }
  result->iterations = iteration;
  // The final correspondences at the estimate (for the covariance).
  if (at_smallest_gate <= options.freeze_after_iterations) {
    Associate(a, b, grid, x, options.min_correspondence_m, options, &corr);
  } else {
    refresh();
  }
  const int n = static_cast<int>(corr.size());
  result->correspondences = n;
  result->inlier_fraction = static_cast<double>(n) / b.usable;
  if (n < options.min_correspondences) {
    result->outcome = ScanMatchOutcome::kTooFewPoints;
    return Status::Ok();
  }
  if (result->inlier_fraction < options.min_inlier_fraction) {
    result->outcome = ScanMatchOutcome::kPoorOverlap;
    return Status::Ok();
  }

  // Step 3: H, M = J^T B over the ranges of both scans, and the residual
  // variance.
  const Eigen::Matrix2d R = Rotation2(x(2));
  const int na = static_cast<int>(a.point.size());
  Eigen::Matrix<double, 3, Eigen::Dynamic> M =
      Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, na + b.point.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double sum_r2 = 0, sum_b2 = 0, radius2 = 0;
  for (const Correspondence& c : corr) {
    const Eigen::Vector3d J = Jacobian(a, b, c, x);
    H += J * J.transpose();
    const Eigen::Vector2d& nrm = a.normal[c.a];
    const Eigen::Vector2d t(-nrm(1), nrm(0));
    const Eigen::Vector2d q = R * b.point[c.b] + x.head<2>();
    const double s_q = t.dot(q - a.centroid[c.a]);
    // The b point's own range.
    const double db = nrm.dot(R * b.direction[c.b]);
    M.col(na + c.b) += J * db;
    double bb = db * db;
    // a's neighbourhood: the line's offset and direction (first order of the
    // total-least-squares fit in the normal offsets of its points).
    const int m = a.hi[c.a] - a.lo[c.a] + 1;
    for (int k = a.lo[c.a]; k <= a.hi[c.a]; ++k) {
      const double s_k = t.dot(a.point[k] - a.centroid[c.a]);
      const double da =
          -nrm.dot(a.direction[k]) * (1.0 / m + s_k * s_q / a.sum_s2[c.a]);
      M.col(k) += J * da;
      bb += da * da;
    }
    sum_r2 += c.residual * c.residual;
    sum_b2 += bb;
    radius2 += b.point[c.b].squaredNorm();
  }
  result->rms_residual_m = std::sqrt(sum_r2 / n);
  // Degeneracy: H of unit normals with theta scaled by the RMS radius.
  const double L = std::sqrt(radius2 / n);
  const Eigen::Vector3d scale(1.0, 1.0, 1.0 / std::max(L, 1e-3));
  const Eigen::Matrix3d Hs = scale.asDiagonal() * H * scale.asDiagonal() / n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> hs_eigen(Hs);
  const double lmin = hs_eigen.eigenvalues()(0);
  result->min_normalized_eigenvalue = lmin;
  // A kept corridor (degenerate_slide_sigma_m): the weak eigenvector of Hs
  // and the same direction in (x, y, theta), its translation of unit length.
  bool slide = false;
  Eigen::Vector3d weak = Eigen::Vector3d::Zero(), slide_dir = weak;
  if (!(lmin >= options.min_normalized_eigenvalue) || !(lmin > 0)) {
    // A corridor: one weak direction, mostly a translation.
    weak = hs_eigen.eigenvectors().col(0);
    const bool corridor =
        options.degenerate_slide_sigma_m > 0 && lmin > 0 && converged &&
        hs_eigen.eigenvalues()(1) >= options.min_normalized_eigenvalue &&
        std::abs(weak(2)) < 0.5;
    if (!corridor) {
      result->outcome = ScanMatchOutcome::kDegenerate;
      return Status::Ok();
    }
    slide = true;
    slide_dir = scale.asDiagonal() * weak;
    slide_dir /= slide_dir.head<2>().norm();
  }
  if (!converged) {
    result->outcome = ScanMatchOutcome::kNotConverged;
    return Status::Ok();
  }
  const double implied =
      n > 3 ? sum_r2 / sum_b2 * n / (n - 3.0) : options.sigma_range_m;
  const double sigma2 =
      std::max(options.sigma_range_m * options.sigma_range_m, implied);
  result->sigma_m = std::sqrt(sigma2);
  const Eigen::Matrix3d H_inv = H.inverse();
  result->hessian_covariance = sigma2 * H_inv;
  Eigen::Matrix3d cov = sigma2 * H_inv * (M * M.transpose()) * H_inv;
  cov = 0.5 * (cov + cov.transpose());
  cov(0, 0) +=
      options.extra_sigma_translation_m * options.extra_sigma_translation_m;
  cov(1, 1) +=
      options.extra_sigma_translation_m * options.extra_sigma_translation_m;
  cov(2, 2) +=
      options.extra_sigma_rotation_rad * options.extra_sigma_rotation_rad;
  if (slide) {
    // Back to the guess along the weak direction, measured where it is an
    // eigenvector (x, y, theta scaled by the RMS radius); the heading moves
    // with it by its own share.
    Eigen::Vector3d dz = result->T_a_b - x;  // still the guess
    dz(2) = WrapAngle(dz(2));
    dz = scale.cwiseInverse().asDiagonal() * dz;
    x += scale.asDiagonal() * weak * weak.dot(dz);
    x(2) = WrapAngle(x(2));
    cov += options.degenerate_slide_sigma_m * options.degenerate_slide_sigma_m *
           slide_dir * slide_dir.transpose();
  }
  if (!cov.allFinite() || cov.llt().info() != Eigen::Success) {
    result->outcome = ScanMatchOutcome::kDegenerate;
    return Status::Ok();
  }
  result->T_a_b = x;
  result->covariance = cov;
  result->slid = slide;
  result->slide_direction = slide_dir.head<2>();
  result->outcome = ScanMatchOutcome::kMatched;
  return Status::Ok();
}

Status FuseRelativePoses(const RelativePoseWithCovariance& first,
                         const RelativePoseWithCovariance& second,
                         RelativePoseWithCovariance* fused,
                         double* mahalanobis2) {
  if (fused == nullptr) return Status::Error("FuseRelativePoses: null output");
  if (!first.T_a_b.allFinite() || !second.T_a_b.allFinite() ||
      !first.covariance.allFinite() || !second.covariance.allFinite()) {
    return Status::Error("FuseRelativePoses: non-finite pose or covariance");
  }
  const Eigen::LLT<Eigen::Matrix3d> l1(first.covariance), l2(second.covariance);
  if (l1.info() != Eigen::Success || l2.info() != Eigen::Success ||
      !first.covariance.isApprox(first.covariance.transpose()) ||
      !second.covariance.isApprox(second.covariance.transpose())) {
    return Status::Error(
        "FuseRelativePoses: a covariance is not symmetric positive definite");
  }
  const Eigen::Matrix3d I1 = l1.solve(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d I2 = l2.solve(Eigen::Matrix3d::Identity());
  Eigen::Vector3d d = second.T_a_b - first.T_a_b;
  d(2) = WrapAngle(d(2));
  const Eigen::Matrix3d cov = (I1 + I2).inverse();
  RelativePoseWithCovariance out;
  out.covariance = 0.5 * (cov + cov.transpose());
  out.T_a_b = first.T_a_b + out.covariance * I2 * d;
  out.T_a_b(2) = WrapAngle(out.T_a_b(2));
  if (mahalanobis2 != nullptr) {
    *mahalanobis2 =
        d.dot((first.covariance + second.covariance).ldlt().solve(d));
  }
  *fused = out;
  return Status::Ok();
}

Status ScanMatchedOdometry(const RelativePoseWithCovariance& odometry,
                           const ScanMatchResult& match,
                           double gate_probability,
                           RelativePoseWithCovariance* out,
                           OdometrySource* source) {
  if (out == nullptr || source == nullptr) {
    return Status::Error("ScanMatchedOdometry: null output");
  }
  if (!(gate_probability > 0 && gate_probability < 1)) {
    return Status::Error(
        "ScanMatchedOdometry: gate_probability must be in "
        "(0, 1)");
  }
  if (!match.ok()) {
    *out = odometry;
    *source = OdometrySource::kMatchFailed;
    return Status::Ok();
  }
  RelativePoseWithCovariance icp;
  icp.T_a_b = match.T_a_b;
  icp.covariance = match.covariance;
  RelativePoseWithCovariance fused;
  double m2 = 0;
  Status s = FuseRelativePoses(odometry, icp, &fused, &m2);
  if (!s.ok()) return s;
  if (m2 > ChiSquareQuantile(gate_probability, 3.0)) {
    *out = odometry;
    *source = OdometrySource::kMatchDisagrees;
    return Status::Ok();
  }
  *out = fused;
  *source = OdometrySource::kFused;
  return Status::Ok();
}

}  // namespace splam
