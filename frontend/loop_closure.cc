#include "frontend/loop_closure.h"

#include <algorithm>
#include <cmath>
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
  if (heading_offsets < 0 || heading_offsets > 20 ||
      !(heading_offset_step_rad >= 0.0) ||
      !std::isfinite(heading_offset_step_rad)) {
    *error =
        "loop closure: heading offsets must be in [0, 20] with a finite "
        "step >= 0";
    return false;
  }
  return true;
}

Status FindLoopClosures(const std::vector<LaserScan>& scans,
                        const std::vector<Eigen::Vector3d>& poses, int k,
                        const ScanMatcherOptions& matcher,
                        const LoopClosureOptions& options,
                        std::vector<LoopClosure>* closures,
                        LoopClosureStats* stats) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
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
  for (int j = 0; j + options.min_gap_scans <= k; ++j) {
    if (!poses[j].allFinite()) {
      return Status::Error("loop closure: pose of scan " + std::to_string(j) +
                           " is not finite");
    }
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
    ScanMatchResult best;
    bool any = false;
    for (int o = -options.heading_offsets; o <= options.heading_offsets; ++o) {
      Eigen::Vector3d g = guess;
      g(2) = WrapAngle(g(2) + o * options.heading_offset_step_rad);
      ScanMatchResult m;
      Status s = MatchScans(scans[j], scans[k], g, matcher, &m);
      if (!s.ok()) {
        return Status::Error("loop closure " + std::to_string(j) + " -> " +
                             std::to_string(k) + ": " + s.message());
      }
      if (m.ok() && (!any || m.inlier_fraction > best.inlier_fraction)) {
        best = m;
        any = true;
      }
    }
    if (!any) {
      ++st->match_failed;
      continue;
    }
    if (best.inlier_fraction < options.min_inlier_fraction ||
        best.rms_residual_m > options.max_rms_residual_m) {
      ++st->rejected;
      continue;
    }
    LoopClosure c;
    c.from = j;
    c.to = k;
    c.T_from_to.T_a_b = best.T_a_b;
    c.T_from_to.covariance = best.covariance;
    c.inlier_fraction = best.inlier_fraction;
    c.rms_residual_m = best.rms_residual_m;
    closures->push_back(c);
    ++st->accepted;
    ++accepted;
  }
  return Status::Ok();
}

}  // namespace splam
