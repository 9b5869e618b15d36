#include "frontend/correlative_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "factors/angle.h"
#include "factors/se2.h"
#include "frontend/scan_matcher.h"

namespace splam {
namespace {

// Returns in the robot frame (beyond 1e6 m is not a return: it would
// overflow the grid's extent).
std::vector<Eigen::Vector2d> RobotFramePoints(const LaserScan& scan) {
  std::vector<Eigen::Vector2d> points;
  const Eigen::Matrix2d R = Rotation2(scan.T_robot_sensor(2));
  for (int i = 0; i < scan.size(); ++i) {
    if (!scan.IsReturn(i) || !(std::abs(scan.ranges_m[i]) < 1e6)) continue;
    const Eigen::Vector2d p = scan.T_robot_sensor.head<2>() + R * scan.Point(i);
    if (p.allFinite() && p.cwiseAbs().maxCoeff() < 1e6) points.push_back(p);
  }
  return points;
}

// One point per thinning cell (the first), then at most max_points evenly.
std::vector<Eigen::Vector2d> Thin(const std::vector<Eigen::Vector2d>& points,
                                  double cell, int max_points) {
  std::vector<Eigen::Vector2d> kept;
  std::vector<std::pair<long, long>> seen;
  for (const Eigen::Vector2d& p : points) {
    const std::pair<long, long> c(static_cast<long>(std::floor(p.x() / cell)),
                                  static_cast<long>(std::floor(p.y() / cell)));
    if (std::find(seen.begin(), seen.end(), c) != seen.end()) continue;
    seen.push_back(c);
    kept.push_back(p);
  }
  if (static_cast<int>(kept.size()) <= max_points) return kept;
  std::vector<Eigen::Vector2d> even;
  for (int i = 0; i < max_points; ++i) {
    even.push_back(kept[static_cast<size_t>(i) * kept.size() / max_points]);
  }
  return even;
}

// A field on cells [0, w) x [0, h); lookups outside are 0.
struct Field {
  int w = 0, h = 0;
  std::vector<float> v;
  float At(int i, int j) const {
    if (i < 0 || j < 0 || i >= w || j >= h) return 0.0f;
    return v[static_cast<size_t>(j) * w + i];
  }
};

struct Block {
  double bound;
  int rotation;
  int i0, j0;  // first fine translation index of the K x K block
  bool operator<(const Block& o) const { return bound < o.bound; }
};

}  // namespace

bool CorrelativeMatcherOptions::IsValid(std::string* error) const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(window_xy_m) || !(window_theta_rad >= 0.0) ||
      !std::isfinite(window_theta_rad) || window_theta_rad > kPi) {
    *error =
        "correlative matching: window_xy_m must be finite and > 0, "
        "window_theta_rad in [0, pi]";
    return false;
  }
  if (!positive(resolution_m) || !positive(sigma_m) ||
      !positive(max_angular_step_rad) || !positive(min_angular_step_rad) ||
      min_angular_step_rad > max_angular_step_rad || !positive(thinning_m)) {
    *error =
        "correlative matching: resolution, sigma, angular steps (min <= "
        "max) and thinning must be finite and > 0";
    return false;
  }
  if (coarse_factor < 1 || coarse_factor > 64 || max_points < 1) {
    *error =
        "correlative matching: coarse_factor must be in [1, 64] and "
        "max_points >= 1";
    return false;
  }
  if (!(exclusion_m >= 0.0) || !std::isfinite(exclusion_m) ||
      !(exclusion_rad >= 0.0) || !std::isfinite(exclusion_rad)) {
    *error = "correlative matching: exclusion zone must be finite and >= 0";
    return false;
  }
  if (max_cells < 1) {
    *error = "correlative matching: max_cells must be >= 1";
    return false;
  }
  return true;
}

Status CorrelativeMatch(const LaserScan& scan_a, const LaserScan& scan_b,
                        const Eigen::Vector3d& T_a_b_guess,
                        const CorrelativeMatcherOptions& o,
                        CorrelativeMatchResult* result) {
  std::string error;
  if (!o.IsValid(&error)) return Status::Error(error);
  if (result == nullptr) {
    return Status::Error("correlative matching: no result");
  }
  const Status s =
      CheckMatchInputs(scan_a, scan_b, T_a_b_guess, "correlative matching");
  if (!s.ok()) return s;
  *result = CorrelativeMatchResult();
  result->T_a_b = T_a_b_guess;
  const std::vector<Eigen::Vector2d> a = RobotFramePoints(scan_a);
  const std::vector<Eigen::Vector2d> b =
      Thin(RobotFramePoints(scan_b), o.thinning_m, o.max_points);
  result->points = static_cast<int>(b.size());
  if (a.empty() || b.empty()) return Status::Ok();

  // Rotations: the cells of b's rotated points at translation index (0, 0),
  // i.e. at t_guess (step 3 of the header).
  const double res = o.resolution_m;
  const int K = o.coarse_factor;
  double reach = 0.0;
  for (const Eigen::Vector2d& p : b) reach = std::max(reach, p.norm());
  const double step =
      std::max(o.min_angular_step_rad,
               std::min(o.max_angular_step_rad, res / std::max(reach, res)));
  // Sizes in double first: the options are only required to be positive,
  // and a window of 1e9 m would overflow an int.
  const double M_d = std::floor(o.window_theta_rad / step);
  const double N_d = std::ceil(o.window_xy_m / res);
  const double kernel_d = std::ceil(3.0 * o.sigma_m / res);
  const double n_d = static_cast<double>(b.size());
  const double blocks_d =
      (2 * M_d + 1) * std::pow(std::floor(2 * N_d / K) + 1, 2.0);
  const double limit = static_cast<double>(o.max_cells);
  if ((2 * M_d + 1) * n_d > limit || blocks_d > limit || kernel_d > 1e4 ||
      N_d > 1e6) {
    return Status::Error(
        "correlative matching: the search (" +
        std::to_string(static_cast<long>(2 * M_d + 1)) + " rotations, " +
        std::to_string(static_cast<long>(2 * N_d + 1)) +
        " translations a side, " + std::to_string(b.size()) +
        " points) needs more than max_cells = " + std::to_string(o.max_cells) +
        " entries; narrow the window or coarsen the grid");
  }
  const int M = static_cast<int>(M_d);
  const int N = static_cast<int>(N_d);
  const int n = static_cast<int>(b.size());
  std::vector<std::vector<Eigen::Vector2d>> rotated(2 * M + 1);
  Eigen::Vector2d lo_b = T_a_b_guess.head<2>(), hi_b = lo_b;
  for (int m = -M; m <= M; ++m) {
    const Eigen::Matrix2d R = Rotation2(T_a_b_guess(2) + m * step);
    for (const Eigen::Vector2d& p : b) {
      rotated[m + M].push_back(R * p + T_a_b_guess.head<2>());
      lo_b = lo_b.cwiseMin(rotated[m + M].back());
      hi_b = hi_b.cwiseMax(rotated[m + M].back());
    }
  }
  result->rotations = 2 * M + 1;

  // 1. The fine field covers a's returns (padded so that the K - 1 cells
  //    below the origin are empty: the coarse bound then needs no special
  //    case) and every translated point of b (lookups need no bounds check).
  const int kernel = static_cast<int>(kernel_d);
  Eigen::Vector2d lo = a[0], hi = a[0];
  for (const Eigen::Vector2d& p : a) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double pad = (kernel + K + 1) * res;
  const double reach_b = (N + 2) * res;
  lo = (lo - Eigen::Vector2d::Constant(pad))
           .cwiseMin(lo_b - Eigen::Vector2d::Constant(reach_b));
  hi = (hi + Eigen::Vector2d::Constant(pad))
           .cwiseMax(hi_b + Eigen::Vector2d::Constant(reach_b));
  const Eigen::Vector2d origin = lo;
  const double w_cells = std::ceil((hi.x() - lo.x()) / res) + 1;
  const double h_cells = std::ceil((hi.y() - lo.y()) / res) + 1;
  if (w_cells * h_cells > static_cast<double>(o.max_cells)) {
    return Status::Error(
        "correlative matching: the scans and the window span " +
        std::to_string(static_cast<long>(w_cells)) + " x " +
        std::to_string(static_cast<long>(h_cells)) + " cells, more than " +
        std::to_string(o.max_cells));
  }
  Field fine;
  fine.w = static_cast<int>(w_cells);
  fine.h = static_cast<int>(h_cells);
  fine.v.assign(static_cast<size_t>(fine.w) * fine.h, 0.0f);
  const double inv2s2 = 1.0 / (2.0 * o.sigma_m * o.sigma_m);
  for (const Eigen::Vector2d& p : a) {
    const int ci = static_cast<int>(std::floor((p.x() - origin.x()) / res));
    const int cj = static_cast<int>(std::floor((p.y() - origin.y()) / res));
    for (int j = cj - kernel; j <= cj + kernel; ++j) {
      for (int i = ci - kernel; i <= ci + kernel; ++i) {
        const Eigen::Vector2d c =
            origin + res * Eigen::Vector2d(i + 0.5, j + 0.5);
        const float f =
            static_cast<float>(std::exp(-(c - p).squaredNorm() * inv2s2));
        float& cell = fine.v[static_cast<size_t>(j) * fine.w + i];
        cell = std::max(cell, f);
      }
    }
  }
  // Coarse field: sliding K x K maximum (rows, then columns).
  Field rowmax = fine, coarse = fine;
  for (int j = 0; j < fine.h; ++j) {
    for (int i = 0; i < fine.w; ++i) {
      float m = 0.0f;
      for (int d = 0; d < K; ++d) m = std::max(m, fine.At(i + d, j));
      rowmax.v[static_cast<size_t>(j) * fine.w + i] = m;
    }
  }
  for (int j = 0; j < fine.h; ++j) {
    for (int i = 0; i < fine.w; ++i) {
      float m = 0.0f;
      for (int d = 0; d < K; ++d) m = std::max(m, rowmax.At(i, j + d));
      coarse.v[static_cast<size_t>(j) * fine.w + i] = m;
    }
  }
  // Flat cell index of each rotated point; a translation (i, j) adds
  // i + j * w, and stays inside the field by construction.
  std::vector<std::vector<long>> cell(2 * M + 1);
  for (int m = 0; m <= 2 * M; ++m) {
    for (const Eigen::Vector2d& q : rotated[m]) {
      const long x = static_cast<long>(std::floor((q.x() - origin.x()) / res));
      const long y = static_cast<long>(std::floor((q.y() - origin.y()) / res));
      cell[m].push_back(y * fine.w + x);
    }
  }
  auto score = [&](const Field& f, int m, int di, int dj) {
    const long offset = di + static_cast<long>(dj) * f.w;
    double sum = 0.0;
    for (const long c : cell[m + M])
      sum += f.v[static_cast<size_t>(c + offset)];
    return sum / n;
  };
  // Blocks in order of their bounds, popped from a heap only as far as the
  // searches need them.
  std::vector<Block> heap, sorted;
  for (int m = -M; m <= M; ++m) {
    for (int j0 = -N; j0 <= N; j0 += K) {
      for (int i0 = -N; i0 <= N; i0 += K) {
        heap.push_back({score(coarse, m, i0, j0), m, i0, j0});
      }
    }
  }
  std::make_heap(heap.begin(), heap.end());
  auto block = [&](size_t r) -> const Block* {
    while (sorted.size() <= r && !heap.empty()) {
      std::pop_heap(heap.begin(), heap.end());
      sorted.push_back(heap.back());
      heap.pop_back();
    }
    return r < sorted.size() ? &sorted[r] : nullptr;
  };

  // Best fine score over the blocks, skipping fine translations that
  // `excluded` rejects.
  struct Best {
    double score = -1.0;
    int m = 0, i = 0, j = 0;
  };
  auto search = [&](auto excluded) {
    Best best;
    for (size_t r = 0;; ++r) {
      const Block* blk = block(r);
      if (blk == nullptr || blk->bound <= best.score) break;
      for (int dj = 0; dj < K; ++dj) {
        for (int di = 0; di < K; ++di) {
          const int i = blk->i0 + di, j = blk->j0 + dj;
          if (std::abs(i) > N || std::abs(j) > N) continue;
          if (excluded(blk->rotation, i, j)) continue;
          ++result->fine_evaluations;
          const double sc = score(fine, blk->rotation, i, j);
          if (sc > best.score) best = {sc, blk->rotation, i, j};
        }
      }
    }
    return best;
  };
  const Best best = search([](int, int, int) { return false; });
  const double ex2 = o.exclusion_m * o.exclusion_m;
  const Best second = search([&](int m, int i, int j) {
    const double d2 =
        res * res * ((i - best.i) * (i - best.i) + (j - best.j) * (j - best.j));
    return d2 < ex2 &&
           std::abs(WrapAngle((m - best.m) * step)) < o.exclusion_rad;
  });
  result->score = std::max(0.0, best.score);
  result->second_score = std::max(0.0, second.score);
  result->T_a_b = Eigen::Vector3d(T_a_b_guess(0) + best.i * res,
                                  T_a_b_guess(1) + best.j * res,
                                  WrapAngle(T_a_b_guess(2) + best.m * step));
  return Status::Ok();
}

}  // namespace splam
