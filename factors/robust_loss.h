// Robust losses for factors: the kernel a factor's squared whitened residual
// goes through (Ceres' convention: cost = 1/2 rho(s), s = ||whitened r||^2).
//
// Each factor family (odometry, loop closure, landmark, prior) may carry one;
// the smoother applies it to every factor of that family, in every solve, in
// the reported cost and in marginalisation. Kinds:
//   none     rho(s) = s (least squares).
//   huber:a  quadratic up to |r| = a, linear beyond (convex; mild outliers).
//   cauchy:a rho(s) = a^2 log(1 + s/a^2) (redescending influence).
//   dcs:phi  dynamic covariance scaling (Agarwal et al., ICRA 2013): the
//            residual is scaled by w = min(1, 2 phi / (phi + s)), i.e.
//            rho'(s) = w^2; rho(s) = s for s <= phi and
//            3 phi - 4 phi^2 / (phi + s) beyond. Bounded (rho <= 3 phi), so a
//            false loop closure costs at most 3/2 phi however wrong it is.
#pragma once

#include <ceres/loss_function.h>

#include <memory>
#include <string>

#include "factors/status.h"

namespace splam {

enum class LossKind { kNone, kHuber, kCauchy, kDcs };

struct LossSpec {
  LossKind kind = LossKind::kNone;
  double scale = 1.0;  ///< a for huber/cauchy, phi for dcs.
  bool robust() const { return kind != LossKind::kNone; }
};

/// "none", "huber:1.5", "cauchy", "dcs:1" (scale defaults to 1). Errors name
/// the spec and what was expected.
Status ParseLossSpec(const std::string& text, LossSpec* spec);
/// The spec as ParseLossSpec reads it back ("cauchy:1").
std::string LossSpecText(const LossSpec& spec);

/// A new loss for `spec`; nullptr for kNone (Ceres' least squares).
std::unique_ptr<ceres::LossFunction> MakeLoss(const LossSpec& spec);

/// rho(s), rho'(s), rho''(s) of `spec` (rho(s) = s, 1, 0 for kNone).
void EvaluateLoss(const LossSpec& spec, double s, double rho[3]);

/// Dynamic covariance scaling as a Ceres loss (see the file comment).
class DcsLoss final : public ceres::LossFunction {
 public:
  explicit DcsLoss(double phi) : phi_(phi) {}
  void Evaluate(double s, double rho[3]) const override;

 private:
  double phi_;
};

}  // namespace splam
