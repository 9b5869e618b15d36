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
// gate already tolerates. Matches that end more than max_correction_m from
// their guess slid (a corridor) and are dropped; of the others, the match
// with the highest inlier fraction wins.
// It is accepted only with an inlier fraction >= min_inlier_fraction and an
// RMS residual <= max_rms_residual_m. A false loop in a repetitive building
// matches fewer points, or matches them worse, than a true one: on intel,
// the only false loop in one of ten seeded runs had an RMS of 2.8 cm, where
// the true ones had 0.6-2.4 cm. At most max_closures_per_scan closures are
// returned per call.
//
// Wide search (wide_search, off by default): a revisit after a long drift
// lies beyond both the radius and ICP's basin. When the ICP stage accepted
// nothing, the robot travelled at least wide_quiet_path_m along the
// estimates since the last accepted closure (or the start; the state is
// LoopClosureStats::last_closure_scan, so pass the same stats on every call:
// where loops are closed often, as on intel, the search never runs) and k is
// a multiple of wide_every_scans, scans j are
// candidates if they are within r_j = min(wide_max_radius_m,
// search_radius_m + wide_drift_fraction * (path length from j to k along
// the estimates)) and max_heading_difference_rad + the correlative rotation
// window of scan k; at most wide_max_candidates, the smallest distance /
// r_j first, no two within min_gap_scans / 2 scans of each other (distinct
// places). Each is matched by correlative search (frontend/
// correlative_matcher.h) over +-r_j and the rotation window, and kept only
// if its score is >= wide_min_score and the best score away from the peak
// is <= wide_max_ambiguity times it (a corridor slides); ICP then refines it
// from the peak; it needs min_inlier_fraction and an RMS residual <=
// wide_max_rms_residual_m (a revisit seen from metres away matches worse
// than a neighbour: 2.6-3.1 cm on a Duke loop5 corridor, where consecutive
// scans have a median of 1.1 cm; that match was a look-alike 6 m along a
// corridor whose doors repeat, README). Such a match is a correction
// of metres, so one is not enough: it is held as pending until a second
// wide match, of a scan k' at most wide_confirm_scans later, agrees with it:
// the relative pose of k and k' the two matches imply, Between(x_j T_jk,
// x_j' T_j'k'), is within wide_confirm_m and wide_confirm_rad of the
// estimate's Between(x_k, x_k') (locally the estimate is good; two wrong
// matches rarely agree). Both are then returned (so a call can return two
// closures, and the first one's `to` is the earlier scan k'). Their covariance
// gets wide_slide_sigma_m^2 more along its weakest translation direction: a
// revisit found from metres away is mostly a corridor seen again, sure
// across the walls and in heading, unsure along them (on Duke loop5 the
// along-corridor offset of one revisit was 0.5 m from one guess and 5.2 m
// from another, both matched by ICP).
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
#include "frontend/correlative_matcher.h"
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
  /// ICP stage: a match whose position moved more than this from its guess
  /// is not a closure. ICP converges from within its correspondence gate
  /// (0.5 m); one that travelled metres slid along a corridor to a
  /// look-alike place. On freiburg-079 (seed 12) one match slid 2.2 m from
  /// a guess that was right to 0.1 m and moved 700 poses by 1.5 m; the true
  /// closures of intel, freiburg-079 and Mines moved at most 0.64 m.
  double max_correction_m = 1.0;
  bool wide_search = false;
  double wide_drift_fraction = 0.15;
  double wide_max_radius_m = 6.0;
  int wide_max_candidates = 2;
  double wide_quiet_path_m = 20.0;
  int wide_every_scans = 1;
  double wide_min_score = 0.5;
  double wide_max_ambiguity = 0.85;
  double wide_max_rms_residual_m = 0.035;
  double wide_slide_sigma_m = 1.0;
  int wide_confirm_scans = 5;
  double wide_confirm_m = 0.3;
  double wide_confirm_rad = 3.0 * kPi / 180.0;
  /// h > 0: in the ICP stage, candidate j is matched against a submap, the
  /// returns of scans j - h .. j + h (never nearer k than
  /// ceil(min_gap_scans / 2) scans) moved with their estimates
  /// (frontend/scan_matcher.h MakeSubmapScan), not scan j alone: a revisit
  /// shares more with several views of a place than with one. The match's
  /// covariance leaves out the error of the neighbours' estimates, and the
  /// inlier and RMS bounds were set for single scans, so a submap closure is
  /// somewhat more trusted than it should be. NOT in the wide stage: there,
  /// from metres away, a submap made wrong places score as well as right ones
  /// (intel, h = 5: wide closures that took the trajectory error from 0.08
  /// to 1.2-1.4 m on two of three seeds).
  int submap_half_window = 0;
  /// Its window_xy_m is replaced by r_j per candidate.
  CorrelativeMatcherOptions correlative;

  bool IsValid(std::string* error) const;
};

struct LoopClosure {
  int from = -1;  ///< the earlier scan j.
  /// The newest scan k; for the first of two confirmed wide closures, the
  /// earlier scan whose match was pending.
  int to = -1;
  RelativePoseWithCovariance T_from_to;
  double inlier_fraction = 0.0;
  double rms_residual_m = 0.0;
};

struct LoopClosureStats {
  int calls = 0;
  /// ICP-stage candidates matched; each ends in exactly one of match_failed,
  /// too_far, rejected or accepted. The wide search adds to match_failed,
  /// rejected and accepted too, but counts its own runs in wide_candidates.
  int candidates = 0;
  int match_failed = 0;  ///< no guess gave a kMatched outcome.
  int rejected = 0;      ///< matched, but below the inlier / RMS bounds.
  /// matched only beyond max_correction_m from the guess (ICP stage).
  int too_far = 0;
  int accepted = 0;
  int wide_candidates = 0;   ///< correlative searches run.
  int wide_ambiguous = 0;    ///< below wide_min_score or too ambiguous.
  int wide_accepted = 0;     ///< closures from the wide search.
  int wide_unconfirmed = 0;  ///< pending matches that expired or disagreed.
  /// State of the search, not statistics (pass the same object each call):
  /// the newest scan k with an accepted closure (-1: none yet), and the wide
  /// match waiting for its confirmation (pending.from < 0: none).
  int last_closure_scan = -1;
  LoopClosure pending;
};

/// Loop closures of scan k against scans[0 .. k - min_gap_scans] (file
/// comment). `poses[i]` is the current estimate of scan i's robot pose
/// (T_w_i); scans and poses must hold at least k + 1 entries. Appends to
/// `closures`; `stats` (optional) accumulates. The matcher's
/// degenerate_slide_sigma_m is ignored (0): loop matches never slide.
Status FindLoopClosures(const std::vector<LaserScan>& scans,
                        const std::vector<Eigen::Vector3d>& poses, int k,
                        const ScanMatcherOptions& matcher_options,
                        const LoopClosureOptions& options,
                        std::vector<LoopClosure>* closures,
                        LoopClosureStats* stats);

}  // namespace splam
