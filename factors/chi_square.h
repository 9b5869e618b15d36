// Chi-square distribution: CDF and quantile, for gates (data association,
// the smoother's full-solve trigger) and NEES consistency bounds.
#pragma once

namespace splam {

/// P(X <= x) for X ~ chi-square with `dof` degrees of freedom (dof > 0).
double ChiSquareCdf(double x, double dof);

/// The x with ChiSquareCdf(x, dof) = p, for 0 < p < 1 (bisection on the CDF,
/// relative accuracy 1e-12).
double ChiSquareQuantile(double p, double dof);

}  // namespace splam
