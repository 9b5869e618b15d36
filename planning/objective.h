// Information objectives for planning: scalar measures of how well a set of
// independent feature (target) estimates is known, larger = better.
//
//   kMinEigenvalue  min_j lambda_min(I_j)          (thesis eq. 3.22; the
//                   largest axis of the worst target's ellipse)
//   kTrace          -sum_j trace(I_j^-1)           (A-optimality: minus the
//                   summed covariance trace, m^2)
//   kLogDet         sum_j log det(I_j)             (D-optimality: minus the
//                   joint entropy up to a constant; -inf if any I_j is
//                   singular)
//
// Information matrices are symmetric; only their upper triangle is read.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

enum class ObjectiveKind { kMinEigenvalue, kTrace, kLogDet };

/// "min_eig" | "trace" | "logdet".
Status ParseObjective(const std::string& name, ObjectiveKind* kind);
const char* ObjectiveName(ObjectiveKind kind);

/// Smallest eigenvalue of the symmetric 2x2 [[a, b], [b, c]], closed form.
template <typename T>
T SymmetricMinEigenvalue2(const T& a, const T& b, const T& c) {
  using std::sqrt;
  const T half_diff = (a - c) / T(2);
  return (a + c) / T(2) - sqrt(half_diff * half_diff + b * b);
}

/// Smallest eigenvalue of a symmetric 2x2 or 3x3 matrix (upper triangle).
double SymmetricMinEigenvalue(const Eigen::Ref<const Eigen::MatrixXd>& m);

/// The contribution of one target's information matrix to the objective, and
/// how contributions combine over targets: min for kMinEigenvalue, sum for the
/// others. Works for any square size (2x2 and 3x3 use closed forms / fixed
/// size decompositions).
double ObjectiveTerm(ObjectiveKind kind,
                     const Eigen::Ref<const Eigen::MatrixXd>& information);
double CombineObjectiveTerms(ObjectiveKind kind, double accumulated,
                             double term);
/// The identity of CombineObjectiveTerms: +inf for min, 0 for sums.
double ObjectiveIdentity(ObjectiveKind kind);

/// The objective over all targets.
double EvaluateObjective(ObjectiveKind kind,
                         const std::vector<Eigen::MatrixXd>& information);

}  // namespace splam
