// Calibration of wheel odometry's turn gain from scan matches.
//
// A differential drive computes its turn as r (dR - dL) / (2 h). When the
// effective half axle h is not the nominal one (tyres that deform, a wheel's
// contact patch off its centre, a castor that drags), every turn of the
// odometry is off by one factor g: true turn = g x odometry turn, in both
// directions and all along the log. A factor that scan matching sees clearly:
// on Mines ParisTech exp1 (BreezySLAM's robot model, h = 165 mm), over the 52
// confident turns of 3 deg or more (fused matches holding over 80 % of the
// points), ICP turns 7.4 % more than the wheel ticks, 7.0 % left and 7.7 %
// right, 7.1 % in the log's first half and 7.6 % in its second (README). This
// estimator, on every fused turn, gives exp1 1.074, exp2 1.076 and Duke loop5
// 0.988.
//
// The estimate is the least-squares gain through the origin of the matched
// turns against the odometry's, with a prior of g = 1 worth prior_pairs turns
// of prior_turn_rad:
//   g = (w0 + sum o_i m_i) / (w0 + sum o_i^2),  w0 = prior_pairs prior_turn^2,
// over the pairs whose odometry turn is at least min_turn_rad (straight
// segments say nothing about g), clamped to [min_gain, max_gain]. The matched
// turn is taken on the odometry's side of +-pi (o + wrap(m - o)). The noise of
// the odometry's own turns biases g towards 1 (regression dilution): by
// var(o) / sum o^2, well under 1 % for turns of 10 deg with a degree of noise.
// Feed it only matches that agree with the odometry (ScanMatchedOdometry's
// kFused): a wrong ICP basin is what would bias it. `splam lines` runs it over
// the whole log before the run (a batch pre-pass), then applies one gain. Bad
// input (a non-finite turn, invalid options) is a Status error and leaves the
// estimate as it was.
#pragma once

#include <string>

#include "factors/angle.h"
#include "factors/status.h"

namespace splam {

struct TurnGainOptions {
  double min_turn_rad = 3.0 * kPi / 180.0;
  double prior_pairs = 5.0;
  double prior_turn_rad = 10.0 * kPi / 180.0;
  double min_gain = 0.8;
  double max_gain = 1.25;

  bool IsValid(std::string* error) const;
};

class TurnGainEstimator {
 public:
  /// Invalid options are reported by the first Add (and gain() stays 1).
  explicit TurnGainEstimator(const TurnGainOptions& options = {});

  /// One scan pair: the odometry's turn and the matched turn [rad]. Pairs
  /// below min_turn_rad are counted as skipped.
  Status Add(double odometry_turn_rad, double matched_turn_rad);

  /// The current estimate of g (1 before any pair).
  double gain() const;
  int pairs_used() const { return used_; }
  int pairs_skipped() const { return skipped_; }

 private:
  TurnGainOptions options_;
  double sum_om_ = 0.0, sum_oo_ = 0.0;
  int used_ = 0, skipped_ = 0;
};

}  // namespace splam
