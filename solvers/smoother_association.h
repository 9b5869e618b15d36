// Nearest-neighbour data association against a Smoother's map (thesis eq.
// 5.27-5.30), so that the smoothers can run without the landmark ids of a
// simulation, exactly as the EKF does (solvers/ekf.h, `known_association =
// false`).
//
// The rule is the one in frontend/data_association.h: the chi-square gate
// (99.99 %, 2 DOF by default) and the exclusive variant (no two observations
// of one scan take the same landmark; an observation whose gated landmarks all
// went to closer observations is dropped, not made a duplicate feature). The
// innovation of observation i against landmark j is nu = z - h(x, l_j) with
// the models of factors/ (LineariseFeatureObservation, the EKF's own
// linearisation), and
//   S = [H_x H_l] Cov(x, l_j) [H_x H_l]^T + R,
// where Cov is the joint marginal covariance of the observing pose and the
// candidate landmarks from Smoother::MarginalCovariance. The pose must have
// its predicted value already: call this after an Update() that composed it
// from its odometry (RunIncremental does so when RunOptions::associate is
// set).
//
// Cost: one covariance query per step over {pose, candidates}. With every
// landmark a candidate (the default) that grows with the map; a candidate
// radius bounds it for point features.
#pragma once

#include <limits>
#include <vector>

#include "factors/graph.h"
#include "factors/status.h"
#include "frontend/data_association.h"
#include "solvers/smoother.h"

namespace splam {

struct SmootherAssociationOptions {
  AssociationOptions association;
  /// Point features only: a landmark whose estimate is farther than this from
  /// the observation's world position (from the pose's estimate) is not a
  /// candidate. Infinity (the default) makes every landmark a candidate, like
  /// the EKF.
  double candidate_radius_m = std::numeric_limits<double>::infinity();
  bool IsValid(std::string* error) const;
};

struct SmootherAssociationStats {
  int observations = 0;
  int associated = 0;  ///< matched to a landmark in the map.
  int created = 0;     ///< new landmarks.
  int dropped = 0;     ///< ambiguous under the exclusive rule.
};

class SmootherAssociator {
 public:
  /// New landmarks get ids first_new_id, first_new_id + 1, ...; pick it
  /// above every id the smoother may already hold.
  explicit SmootherAssociator(
      SmootherAssociationOptions options = SmootherAssociationOptions(),
      LandmarkId first_new_id = 0);

  /// `edges` are landmark observations (point, range-bearing or line) made
  /// from `pose`. Rewrites each edge's landmark id (`other`) to the associated
  /// landmark or to a new id (which the caller adds to the smoother, e.g. with
  /// AddLandmark(id, kind, nullptr)), and removes the dropped ones. Errors
  /// (unknown or marginalised pose, an edge that is no feature observation or
  /// not from `pose`, NaN/Inf, information not SPD, a failed covariance
  /// query) name the edge's index and input line; on error `edges` and the
  /// statistics are unchanged.
  Status Associate(PoseId pose, Smoother* smoother, std::vector<Edge>* edges);

  const SmootherAssociationStats& stats() const { return stats_; }

 private:
  SmootherAssociationOptions options_;
  LandmarkId next_id_;
  SmootherAssociationStats stats_;
};

}  // namespace splam
