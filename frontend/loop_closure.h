// Loop closures by scan matching: the newest scan k is matched against
// earlier scans whose estimated pose is near, and each accepted match becomes
// a relative-pose factor between two non-adjacent poses (the smoother's
// "loop" family).
//
// Candidates: scans j <= k - min_gap_scans whose estimated position is within
// search_radius_m of scan k's and whose heading differs by less than
// max_heading_difference_rad (a laser sees little of a place from the other
// side), nearest first, at most max_candidates of them. Each candidate is
// matched (frontend/scan_matcher.h MatchScans) from the guess the estimates
// give, Between(x_j, x_k), turned by 0, +-1, ..., +-heading_offsets times
// heading_offset_step_rad: a drifted heading is what puts a revisit outside
// ICP's basin, while the position error is what the 0.5 m correspondence
// gate already tolerates. The match with the highest inlier fraction wins.
// It is accepted only with an inlier fraction >= min_inlier_fraction and an
// RMS residual <= max_rms_residual_m. A false loop in a repetitive building
// matches fewer points, or matches them worse, than a true one: on intel,
// the only false loop in one of ten seeded runs had an RMS of 2.8 cm, where
// the true ones had 0.6-2.4 cm. At most max_closures_per_scan closures are
// returned per call.
//
// The covariance is the matcher's (with its extra sigmas), i.e. the factor's
// Lambda. Bad input (k out of range, sizes that differ, a non-finite pose,
// invalid options) is a Status error; a failed or rejected match is not an
// error but a count in LoopClosureStats.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/angle.h"
#include "factors/laser_scan.h"
#include "factors/motion_model.h"
#include "factors/status.h"
#include "frontend/scan_matcher.h"

namespace splam {

struct LoopClosureOptions {
  int min_gap_scans = 50;
  double search_radius_m = 3.0;
  double max_heading_difference_rad = 0.8;
  int max_candidates = 6;
  int max_closures_per_scan = 1;
  double min_inlier_fraction = 0.6;
  double max_rms_residual_m = 0.02;
  int heading_offsets = 2;
  double heading_offset_step_rad = 5.0 * kPi / 180.0;

  bool IsValid(std::string* error) const;
};

struct LoopClosure {
  int from = -1;  ///< the earlier scan j.
  int to = -1;    ///< the newest scan k.
  RelativePoseWithCovariance T_from_to;
  double inlier_fraction = 0.0;
  double rms_residual_m = 0.0;
};

struct LoopClosureStats {
  int calls = 0;
  int candidates = 0;    ///< candidates matched.
  int match_failed = 0;  ///< no guess gave a kMatched outcome.
  int rejected = 0;      ///< matched, but below the inlier / RMS bounds.
  int accepted = 0;
};

/// Loop closures of scan k against scans[0 .. k - min_gap_scans] (file
/// comment). `poses[i]` is the current estimate of scan i's robot pose
/// (T_w_i); scans and poses must hold at least k + 1 entries. Appends to
/// `closures`; `stats` (optional) accumulates.
Status FindLoopClosures(const std::vector<LaserScan>& scans,
                        const std::vector<Eigen::Vector3d>& poses, int k,
                        const ScanMatcherOptions& matcher,
                        const LoopClosureOptions& options,
                        std::vector<LoopClosure>* closures,
                        LoopClosureStats* stats);

}  // namespace splam
