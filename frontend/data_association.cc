#include "frontend/data_association.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "factors/chi_square.h"

namespace splam {
namespace {

std::string CandidateName(const AssociationCandidate& c) {
  return "association candidate (feature id " + std::to_string(c.feature_id) +
         ")";
}

Status CandidateDistance(const AssociationCandidate& c, double* d2) {
  Status s = SquaredMahalanobis(c.innovation, c.innovation_covariance, d2);
  if (!s.ok()) return Status::Error(CandidateName(c) + ": " + s.message());
  return Status::Ok();
}

}  // namespace

bool AssociationOptions::IsValid(std::string* error) const {
  if (!(gate_probability > 0.0 && gate_probability < 1.0)) {
    *error = "gate_probability must lie in (0, 1), got " +
             std::to_string(gate_probability);
    return false;
  }
  return true;
}

Status SquaredMahalanobis(const Eigen::VectorXd& innovation,
                          const Eigen::MatrixXd& innovation_covariance,
                          double* mahalanobis_sq) {
  const Eigen::Index n = innovation.size();
  if (n == 0 || innovation_covariance.rows() != n ||
      innovation_covariance.cols() != n) {
    return Status::Error("innovation has size " + std::to_string(n) +
                         " but its covariance is " +
                         std::to_string(innovation_covariance.rows()) + "x" +
                         std::to_string(innovation_covariance.cols()));
  }
  if (!innovation.allFinite() || !innovation_covariance.allFinite()) {
    return Status::Error("innovation or its covariance has a NaN or Inf entry");
  }
  const double scale = innovation_covariance.cwiseAbs().maxCoeff();
  if ((innovation_covariance - innovation_covariance.transpose())
          .cwiseAbs()
          .maxCoeff() > 1e-9 * scale) {
    return Status::Error("innovation covariance is not symmetric");
  }
  Eigen::LLT<Eigen::MatrixXd> llt(innovation_covariance);
  if (llt.info() != Eigen::Success || scale <= 0.0 ||
      !llt.matrixLLT().allFinite()) {
    return Status::Error("innovation covariance is not positive definite");
  }
  const Eigen::VectorXd w = llt.matrixL().solve(innovation);
  const double d2 = w.squaredNorm();
  if (!std::isfinite(d2)) {
    return Status::Error("squared Mahalanobis distance overflows");
  }
  *mahalanobis_sq = d2;
  return Status::Ok();
}

double AssociationGate(const AssociationOptions& options, int dof) {
  return ChiSquareQuantile(options.gate_probability, dof);
}

Status AssociateNearestNeighbour(
    const std::vector<AssociationCandidate>& candidates,
    const AssociationOptions& options, Association* result) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  Association best;
  best.mahalanobis_sq = std::numeric_limits<double>::infinity();
  int best_index = -1;
  for (size_t i = 0; i < candidates.size(); ++i) {
    double d2 = 0;
    Status s = CandidateDistance(candidates[i], &d2);
    if (!s.ok()) return s;
    if (d2 < best.mahalanobis_sq) {
      best.mahalanobis_sq = d2;
      best_index = static_cast<int>(i);
    }
  }
  if (best_index < 0) {
    best.gate = AssociationGate(options, 2);
    best.mahalanobis_sq = 0;
    *result = best;
    return Status::Ok();
  }
  const AssociationCandidate& c = candidates[best_index];
  best.gate = AssociationGate(options, static_cast<int>(c.innovation.size()));
  if (best.mahalanobis_sq <= best.gate) {
    best.is_new = false;
    best.feature_id = c.feature_id;
    best.candidate_index = best_index;
  }
  *result = best;
  return Status::Ok();
}

Status AssociateKnown(int true_feature_id,
                      const std::vector<AssociationCandidate>& candidates,
                      const AssociationOptions& options, Association* result) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  Association a;
  a.gate = AssociationGate(options, 2);
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i].feature_id != true_feature_id) continue;
    double d2 = 0;
    Status s = CandidateDistance(candidates[i], &d2);
    if (!s.ok()) return s;
    a.is_new = false;
    a.feature_id = true_feature_id;
    a.candidate_index = static_cast<int>(i);
    a.mahalanobis_sq = d2;
    a.gate = AssociationGate(options,
                             static_cast<int>(candidates[i].innovation.size()));
    break;
  }
  *result = a;
  return Status::Ok();
}

Status AssociateNearestNeighbourExclusive(
    const std::vector<std::vector<AssociationCandidate>>& candidates,
    const AssociationOptions& options, std::vector<Association>* results) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);
  // (d^2, observation, candidate index) of every pair inside its gate.
  std::vector<std::tuple<double, int, int>> gated;
  std::vector<Association> out(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) {
    out[i].gate = AssociationGate(options, 2);
    out[i].mahalanobis_sq = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < candidates[i].size(); ++j) {
      const AssociationCandidate& c = candidates[i][j];
      double d2 = 0;
      Status s = CandidateDistance(c, &d2);
      if (!s.ok()) {
        return Status::Error("observation " + std::to_string(i) + ": " +
                             s.message());
      }
      out[i].mahalanobis_sq = std::min(out[i].mahalanobis_sq, d2);
      const double gate =
          AssociationGate(options, static_cast<int>(c.innovation.size()));
      if (d2 <= gate) {
        gated.emplace_back(d2, static_cast<int>(i), static_cast<int>(j));
      }
    }
    if (candidates[i].empty()) out[i].mahalanobis_sq = 0;
  }
  std::sort(gated.begin(), gated.end());
  for (const auto& g : gated) out[std::get<1>(g)].ambiguous = true;
  std::vector<int> taken;  // feature ids already assigned
  for (const auto& [d2, i, j] : gated) {
    if (!out[i].is_new) continue;  // already matched closer
    const int id = candidates[i][j].feature_id;
    if (std::find(taken.begin(), taken.end(), id) != taken.end()) continue;
    taken.push_back(id);
    out[i].is_new = false;
    out[i].ambiguous = false;
    out[i].feature_id = id;
    out[i].candidate_index = j;
    out[i].mahalanobis_sq = d2;
    out[i].gate = AssociationGate(
        options, static_cast<int>(candidates[i][j].innovation.size()));
  }
  *results = std::move(out);
  return Status::Ok();
}

}  // namespace splam
