#include "frontend/loop_closure.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>

#include "factors/se2.h"

namespace splam {

bool LoopClosureOptions::IsValid(std::string* error) const {
  if (min_gap_scans < 1) {
    *error = "loop closure: min_gap_scans must be >= 1";
    return false;
  }
  if (!(search_radius_m > 0.0) || !std::isfinite(search_radius_m)) {
    *error = "loop closure: search radius must be finite and > 0";
    return false;
  }
  if (!(max_heading_difference_rad > 0.0) ||
      !std::isfinite(max_heading_difference_rad)) {
    *error = "loop closure: max heading difference must be finite and > 0";
    return false;
  }
  if (max_candidates < 1 || max_closures_per_scan < 1) {
    *error =
        "loop closure: max_candidates and max_closures_per_scan must be "
        ">= 1";
    return false;
  }
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0)) {
    *error = "loop closure: min inlier fraction must be in [0, 1]";
    return false;
  }
  if (!(max_rms_residual_m > 0.0) || !std::isfinite(max_rms_residual_m)) {
    *error = "loop closure: max RMS residual must be finite and > 0";
    return false;
  }
  if (!(max_correction_m > 0.0)) {  // +inf allowed: no bound
    *error = "loop closure: max correction must be > 0";
    return false;
  }
  if (heading_offsets < 0 || heading_offsets > 20 ||
      !(heading_offset_step_rad >= 0.0) ||
      !std::isfinite(heading_offset_step_rad)) {
    *error =
        "loop closure: heading offsets must be in [0, 20] with a finite "
        "step >= 0";
    return false;
  }
  if (!(wide_drift_fraction >= 0.0) || !std::isfinite(wide_drift_fraction) ||
      !(wide_max_radius_m > 0.0) || !std::isfinite(wide_max_radius_m) ||
      wide_max_candidates < 1 || !(wide_quiet_path_m >= 0.0) ||
      !std::isfinite(wide_quiet_path_m) || wide_every_scans < 1) {
    *error =
        "loop closure: wide search needs a finite drift fraction >= 0, a "
        "finite max radius > 0, max candidates >= 1, a finite quiet path >= 0 "
        "and "
        "every >= 1 scans";
    return false;
  }
  if (!(wide_min_score >= 0.0 && wide_min_score <= 1.0) ||
      !(wide_max_ambiguity >= 0.0 && wide_max_ambiguity <= 1.0)) {
    *error = "loop closure: wide min score and max ambiguity must be in [0, 1]";
    return false;
  }
  if (!(wide_slide_sigma_m >= 0.0) || !std::isfinite(wide_slide_sigma_m)) {
    *error = "loop closure: wide slide sigma must be finite and >= 0";
    return false;
  }
  if (!(wide_max_rms_residual_m > 0.0) ||
      !std::isfinite(wide_max_rms_residual_m) || wide_confirm_scans < 1 ||
      !(wide_confirm_m >= 0.0) || !std::isfinite(wide_confirm_m) ||
      !(wide_confirm_rad >= 0.0) || !std::isfinite(wide_confirm_rad)) {
    *error =
        "loop closure: wide max RMS must be finite and > 0, confirm scans "
        ">= 1, confirm bounds finite and >= 0";
    return false;
  }
  if (wide_every_scans > wide_confirm_scans) {
    *error = "loop closure: wide searches every " +
             std::to_string(wide_every_scans) + " scans could never confirm " +
             "within " + std::to_string(wide_confirm_scans) + " scans";
    return false;
  }
  if (submap_half_window < 0 || submap_half_window > 100) {
    *error = "loop closure: submap half window must be in [0, 100]";
    return false;
  }
  if (!correlative.IsValid(error)) return false;
  return true;
}

namespace {

LoopClosure MakeClosure(const ScanMatchResult& m, int j, int k) {
  LoopClosure c;
  c.from = j;
  c.to = k;
  c.T_from_to.T_a_b = m.T_a_b;
  c.T_from_to.covariance = m.covariance;
  c.inlier_fraction = m.inlier_fraction;
  c.rms_residual_m = m.rms_residual_m;
  return c;
}

// Accepts `best` as the closure j -> k under the inlier and RMS bounds.
bool Accept(const ScanMatchResult& best, int j, int k,
            const LoopClosureOptions& options,
            std::vector<LoopClosure>* closures, LoopClosureStats* st) {
  if (best.inlier_fraction < options.min_inlier_fraction ||
      best.rms_residual_m > options.max_rms_residual_m) {
    ++st->rejected;
    return false;
  }
  closures->push_back(MakeClosure(best, j, k));
  ++st->accepted;
  st->last_closure_scan = k;
  return true;
}

Status MatchError(int j, int k, const Status& s) {
  return Status::Error("loop closure " + std::to_string(j) + " -> " +
                       std::to_string(k) + ": " + s.message());
}

// The reference for candidate j: scan j, or its submap (submap_half_window),
// which never reaches scans within ceil(min_gap_scans / 2) of k (so never k
// itself, whose own returns would confirm its estimate).
Status Reference(const std::vector<LaserScan>& scans,
                 const std::vector<Eigen::Vector3d>& poses, int j, int k,
                 const LoopClosureOptions& options, LaserScan* submap,
                 const LaserScan** reference) {
  *reference = &scans[j];
  if (options.submap_half_window == 0) return Status::Ok();
  const int last =
      std::max(j, std::min(j + options.submap_half_window,
                           k - std::max(1, (options.min_gap_scans + 1) / 2)));
  Status s =
      MakeSubmapScan(scans, poses, j,
                     std::max(0, j - options.submap_half_window), last, submap);
  if (!s.ok()) return MatchError(j, k, s);
  *reference = submap;
  return Status::Ok();
}

// Distance travelled along the estimates from scan a to scan b >= a.
double PathLength(const std::vector<Eigen::Vector3d>& poses, int a, int b) {
  double length = 0.0;
  for (int i = a + 1; i <= b; ++i) {
    length += (poses[i].head<2>() - poses[i - 1].head<2>()).norm();
  }
  return length;
}

// The wide stage of the file comment.
Status WideSearch(const std::vector<LaserScan>& scans,
                  const std::vector<Eigen::Vector3d>& poses, int k,
                  const ScanMatcherOptions& matcher,
                  const LoopClosureOptions& options,
                  std::vector<LoopClosure>* closures, LoopClosureStats* st) {
  std::vector<double> path(k + 1, 0.0);
  for (int i = 1; i <= k; ++i)
    path[i] = path[i - 1] + PathLength(poses, i - 1, i);
  const Eigen::Vector3d& x_k = poses[k];
  const double max_turn =
      options.max_heading_difference_rad + options.correlative.window_theta_rad;
  std::vector<std::tuple<double, int, double>> candidates;
  for (int j = 0; j + options.min_gap_scans <= k; ++j) {
    const double r =
        std::min(options.wide_max_radius_m,
                 options.search_radius_m +
                     options.wide_drift_fraction * (path[k] - path[j]));
    const double d = (poses[j].head<2>() - x_k.head<2>()).norm();
    if (d < r && std::abs(WrapAngle(poses[j](2) - x_k(2))) < max_turn) {
      candidates.emplace_back(d / r, j, r);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<int> tried;
  for (const auto& [ratio, j, r] : candidates) {
    if (static_cast<int>(tried.size()) >= options.wide_max_candidates) break;
    bool near_tried = false;
    for (int t : tried) {
      near_tried = near_tried || 2 * std::abs(t - j) < options.min_gap_scans;
    }
    if (near_tried) continue;
    tried.push_back(j);
    ++st->wide_candidates;
    CorrelativeMatcherOptions co = options.correlative;
    co.window_xy_m = r;
    CorrelativeMatchResult cm;
    Status s = CorrelativeMatch(scans[j], scans[k],
                                Between<double>(poses[j], x_k), co, &cm);
    if (!s.ok()) return MatchError(j, k, s);
    if (cm.score < options.wide_min_score ||
        cm.second_score > options.wide_max_ambiguity * cm.score) {
      ++st->wide_ambiguous;
      continue;
    }
    ScanMatchResult m;
    s = MatchScans(scans[j], scans[k], cm.T_a_b, matcher, &m);
    if (!s.ok()) return MatchError(j, k, s);
    if (!m.ok()) {
      ++st->match_failed;
      continue;
    }
    if (m.inlier_fraction < options.min_inlier_fraction ||
        m.rms_residual_m > options.wide_max_rms_residual_m) {
      ++st->rejected;
      continue;
    }
    // A revisit matched from metres away is often a corridor seen again:
    // its heading and its offset across the walls are sure, its offset
    // along them rests on a door or two. That direction (the largest
    // variance of x, y) gets wide_slide_sigma_m more.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(
        m.covariance.topLeftCorner<2, 2>());
    const Eigen::Vector2d slide = es.eigenvectors().col(1);
    m.covariance.topLeftCorner<2, 2>() += options.wide_slide_sigma_m *
                                          options.wide_slide_sigma_m * slide *
                                          slide.transpose();
    const LoopClosure c = MakeClosure(m, j, k);
    LoopClosure& p = st->pending;
    if (p.from >= 0 && k > p.to && k - p.to <= options.wide_confirm_scans) {
      const Eigen::Vector3d implied =
          Between<double>(Compose<double>(poses[p.from], p.T_from_to.T_a_b),
                          Compose<double>(poses[j], c.T_from_to.T_a_b));
      const Eigen::Vector3d estimated = Between<double>(poses[p.to], x_k);
      const Eigen::Vector3d e = implied - estimated;
      if (e.head<2>().norm() <= options.wide_confirm_m &&
          std::abs(WrapAngle(e(2))) <= options.wide_confirm_rad) {
        closures->push_back(p);
        closures->push_back(c);
        st->accepted += 2;
        st->wide_accepted += 2;
        st->last_closure_scan = k;
        p = LoopClosure();
        return Status::Ok();
      }
    }
    if (p.from >= 0) ++st->wide_unconfirmed;
    p = c;
    return Status::Ok();
  }
  return Status::Ok();
}

}  // namespace

Status FindLoopClosures(const std::vector<LaserScan>& scans,
                        const std::vector<Eigen::Vector3d>& poses, int k,
                        const ScanMatcherOptions& matcher_options,
                        const LoopClosureOptions& options,
                        std::vector<LoopClosure>* closures,
                        LoopClosureStats* stats) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  // A corridor seen again can be metres off along itself: loop matches never
  // slide (ScanMatcherOptions::degenerate_slide_sigma_m).
  ScanMatcherOptions matcher = matcher_options;
  matcher.degenerate_slide_sigma_m = 0.0;
  if (!matcher.IsValid(&error)) {
    return Status::Error("loop closure: " + error);
  }
  if (closures == nullptr) {
    return Status::Error("loop closure: no output vector");
  }
  if (k < 0 || k >= static_cast<int>(scans.size()) ||
      k >= static_cast<int>(poses.size())) {
    return Status::Error("loop closure: scan " + std::to_string(k) +
                         " is out of range (" + std::to_string(scans.size()) +
                         " scans, " + std::to_string(poses.size()) + " poses)");
  }
  if (!poses[k].allFinite()) {
    return Status::Error("loop closure: pose of scan " + std::to_string(k) +
                         " is not finite");
  }
  LoopClosureStats local;
  LoopClosureStats* st = stats != nullptr ? stats : &local;
  ++st->calls;
  const Eigen::Vector3d& x_k = poses[k];
  std::vector<std::pair<double, int>> candidates;
  for (int j = 0; j < k; ++j) {  // the wide search reads them all
    if (!poses[j].allFinite()) {
      return Status::Error("loop closure: pose of scan " + std::to_string(j) +
                           " is not finite");
    }
  }
  for (int j = 0; j + options.min_gap_scans <= k; ++j) {
    const double d = (poses[j].head<2>() - x_k.head<2>()).norm();
    if (d < options.search_radius_m &&
        std::abs(WrapAngle(poses[j](2) - x_k(2))) <
            options.max_heading_difference_rad) {
      candidates.emplace_back(d, j);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  if (static_cast<int>(candidates.size()) > options.max_candidates) {
    candidates.resize(options.max_candidates);
  }
  int accepted = 0;
  for (const auto& [distance, j] : candidates) {
    if (accepted >= options.max_closures_per_scan) break;
    ++st->candidates;
    const Eigen::Vector3d guess = Between<double>(poses[j], x_k);
    LaserScan submap;
    const LaserScan* reference = nullptr;
    Status rs = Reference(scans, poses, j, k, options, &submap, &reference);
    if (!rs.ok()) return rs;
    ScanMatchResult best;
    bool any = false;
    bool slid = false;
    for (int o = -options.heading_offsets; o <= options.heading_offsets; ++o) {
      Eigen::Vector3d g = guess;
      g(2) = WrapAngle(g(2) + o * options.heading_offset_step_rad);
      ScanMatchResult m;
      Status s = MatchScans(*reference, scans[k], g, matcher, &m);
      if (!s.ok()) return MatchError(j, k, s);
      if (!m.ok()) continue;
      if ((m.T_a_b.head<2>() - guess.head<2>()).norm() >
          options.max_correction_m) {
        slid = true;
        continue;
      }
      if (!any || m.inlier_fraction > best.inlier_fraction) {
        best = m;
        any = true;
      }
    }
    if (!any) {
      ++(slid ? st->too_far : st->match_failed);
      continue;
    }
    if (Accept(best, j, k, options, closures, st)) ++accepted;
  }
  if (st->pending.from >= 0 &&
      k - st->pending.to > options.wide_confirm_scans) {
    ++st->wide_unconfirmed;
    st->pending = LoopClosure();
  }
  if (accepted == 0 && options.wide_search &&
      k % options.wide_every_scans == 0 &&
      PathLength(poses, std::max(0, st->last_closure_scan), k) >=
          options.wide_quiet_path_m) {
    return WideSearch(scans, poses, k, matcher, options, closures, st);
  }
  return Status::Ok();
}

}  // namespace splam
