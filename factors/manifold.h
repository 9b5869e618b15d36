// Manifolds for splam's parameter blocks: Euclidean coordinates with (at most)
// one angle coordinate that wraps to (-pi, pi].
//
//   Plus(x, delta)  = x + delta, with the angle coordinate wrapped;
//   Minus(y, x)     = y - x,     with the angle difference wrapped.
// Both Jacobians are the identity in ambient coordinates. This is R^2 x S^1 for
// SE(2) poses (x, y, theta) and S^1 x R for lines (alpha, d). The optimum does
// not depend on the choice of retraction; R^2 x S^1 keeps the
// marginalisation prior (GaussianPriorFactor) trivially linear in the tangent.
#pragma once

#include <ceres/manifold.h>

#include "factors/angle.h"

namespace splam {

template <int kSize, int kAngleIndex>
class AngleWrappedManifold final : public ceres::Manifold {
  static_assert(kAngleIndex >= 0 && kAngleIndex < kSize, "angle index");

 public:
  int AmbientSize() const override { return kSize; }
  int TangentSize() const override { return kSize; }

  bool Plus(const double* x, const double* delta,
            double* x_plus_delta) const override {
    for (int i = 0; i < kSize; ++i) x_plus_delta[i] = x[i] + delta[i];
    x_plus_delta[kAngleIndex] = WrapAngle(x_plus_delta[kAngleIndex]);
    return true;
  }
  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    SetIdentity(jacobian);
    return true;
  }
  bool Minus(const double* y, const double* x,
             double* y_minus_x) const override {
    for (int i = 0; i < kSize; ++i) y_minus_x[i] = y[i] - x[i];
    y_minus_x[kAngleIndex] = WrapAngle(y_minus_x[kAngleIndex]);
    return true;
  }
  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    SetIdentity(jacobian);
    return true;
  }

 private:
  static void SetIdentity(double* m) {
    for (int r = 0; r < kSize; ++r)
      for (int c = 0; c < kSize; ++c) m[r * kSize + c] = (r == c) ? 1.0 : 0.0;
  }
};

/// The one SE(2) manifold: (x, y, theta) with theta wrapped.
using Se2Manifold = AngleWrappedManifold<3, 2>;
/// Line landmarks (alpha, d) with alpha wrapped.
using LineManifold = AngleWrappedManifold<2, 0>;

}  // namespace splam
