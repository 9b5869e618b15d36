// Data association: nearest neighbour with a chi-square gate (thesis eq.
// 5.27-5.30), for any feature model and any estimator (EKF, smoother).
//
// The caller predicts each candidate feature's measurement with its own model
// (factors/range_bearing_factor.h, factors/line_factor.h, ...) and hands over,
// per candidate, the innovation nu = z - h(x, lambda) and its covariance
//   S = H P H^T + R.
// Angles in nu MUST already be wrapped to (-pi, pi] by the caller
// (WrapAngle). That is what keeps a line seen at alpha = +pi - eps and
// predicted at -pi + eps one feature, not two (the thesis' duplicate lines at
// alpha = +-pi, section 5.3.3.1).
//
// The squared Mahalanobis distance d^2 = nu^T S^-1 nu of a correct
// association is chi-square with dim(nu) degrees of freedom. A candidate is
// inside the gate when d^2 <= ChiSquareQuantile(gate_probability, dim(nu))
// (18.42 for 99.99 % and 2 DOF). The nearest candidate inside the gate wins;
// with none inside, the observation is a new feature.
//
// Known association (simulation): AssociateKnown looks the true id up among
// the candidates, ignoring the gate, and still reports d^2 for diagnostics.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "factors/status.h"

namespace splam {

/// One feature that an observation might belong to.
struct AssociationCandidate {
  int feature_id = -1;                    ///< the caller's id of the feature.
  Eigen::VectorXd innovation;             ///< z - h(x, lambda), angles wrapped.
  Eigen::MatrixXd innovation_covariance;  ///< S = H P H^T + R (SPD).
};

struct AssociationOptions {
  /// Probability mass inside the gate (thesis: 99.99 %).
  double gate_probability = 0.9999;
  bool IsValid(std::string* error) const;
};

struct Association {
  bool is_new = true;         ///< no candidate inside the gate.
  int feature_id = -1;        ///< the matched feature (valid unless is_new).
  int candidate_index = -1;   ///< index into the candidate list, or -1.
  double mahalanobis_sq = 0;  ///< d^2 of the match (or of the nearest, if new).
  double gate = 0;            ///< the chi-square gate that was applied.
  /// Exclusive association only: the observation had candidates inside the
  /// gate but all of them went to closer observations. is_new is true; the
  /// caller should drop it rather than start a duplicate feature.
  bool ambiguous = false;
};

/// d^2 = nu^T S^-1 nu. Errors: size mismatch, NaN/Inf, S not SPD.
Status SquaredMahalanobis(const Eigen::VectorXd& innovation,
                          const Eigen::MatrixXd& innovation_covariance,
                          double* mahalanobis_sq);

/// The gate chi2^-1(gate_probability, dof).
double AssociationGate(const AssociationOptions& options, int dof);

/// Nearest neighbour inside the gate. An empty list gives a new feature.
/// Errors (bad candidate: size mismatch, NaN/Inf, non-SPD S) name the
/// candidate's feature id; on error *result is unchanged.
Status AssociateNearestNeighbour(
    const std::vector<AssociationCandidate>& candidates,
    const AssociationOptions& options, Association* result);

/// Known association: the candidate with feature_id == true_feature_id, or a
/// new feature if there is none. No gate is applied (result.gate is still
/// filled in); d^2 is reported.
Status AssociateKnown(int true_feature_id,
                      const std::vector<AssociationCandidate>& candidates,
                      const AssociationOptions& options, Association* result);

/// Several observations of one scan at once: nearest neighbour inside the
/// gate with the constraint that no two observations take the same feature
/// (greedy on increasing d^2 over all gated pairs). candidates[i] are the
/// candidates of observation i; (*results)[i] its association.
Status AssociateNearestNeighbourExclusive(
    const std::vector<std::vector<AssociationCandidate>>& candidates,
    const AssociationOptions& options, std::vector<Association>* results);

}  // namespace splam
