// Square-root information: the ONE place where residuals are whitened.
//
// With information Omega = L * L^T (L lower-triangular, from the Cholesky
// factorisation), r^T Omega r = || L^T r ||^2, so the whitened residual is
// U * r with U = L^T (upper-triangular). Ceres' pose_graph_2d example uses
// L * r instead, which is only right for diagonal information; a test with
// off-diagonal information catches the difference (tests/factors/noise_test).
//
// Validation (bad input, not a programmer error): every entry finite, the
// matrix symmetric to a relative 1e-9, and positive definite.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <sstream>
#include <string>

#include "factors/status.h"

namespace splam {

/// Checks that `m` is a finite, symmetric, positive-definite matrix.
/// `what` names the matrix in the error ("information", "covariance").
template <int N>
Status ValidateSpd(const Eigen::Matrix<double, N, N>& m, const char* what) {
  if (!m.allFinite()) {
    return Status::Error(std::string(what) + " has a NaN or Inf entry");
  }
  const double scale = m.cwiseAbs().maxCoeff();
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
    return Status::Error(std::string(what) + " is not symmetric");
  }
  Eigen::LLT<Eigen::Matrix<double, N, N>> llt(m);
  // Eigen's LLT can report success with NaN/Inf in the factor when entries
  // span the double range (1e-300 next to 1e300): that is not SPD either.
  if (llt.info() != Eigen::Success || scale <= 0.0 ||
      !llt.matrixLLT().allFinite()) {
    std::ostringstream os;
    os << what << " is not positive definite (eigenvalues: "
       << Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>>(m)
              .eigenvalues()
              .transpose()
       << ")";
    return Status::Error(os.str());
  }
  return Status::Ok();
}

/// U = L^T where information = L * L^T. Returns an error for non-SPD input.
template <int N>
Status SqrtInformationFromInformation(
    const Eigen::Matrix<double, N, N>& information,
    Eigen::Matrix<double, N, N>* sqrt_information) {
  Status s = ValidateSpd<N>(information, "information");
  if (!s.ok()) return s;
  Eigen::LLT<Eigen::Matrix<double, N, N>> llt(information);
  const Eigen::Matrix<double, N, N> u = llt.matrixU();
  if (!u.allFinite()) {
    // Entries near the double range overflow inside the factorisation.
    return Status::Error(
        "information is too large to factor (its square root overflows)");
  }
  *sqrt_information = u;
  return Status::Ok();
}

/// U with U^T U = covariance^-1. Returns an error for non-SPD input.
template <int N>
Status SqrtInformationFromCovariance(
    const Eigen::Matrix<double, N, N>& covariance,
    Eigen::Matrix<double, N, N>* sqrt_information) {
  Status s = ValidateSpd<N>(covariance, "covariance");
  if (!s.ok()) return s;
  const Eigen::Matrix<double, N, N> information = covariance.inverse().eval();
  const Eigen::Matrix<double, N, N> symmetric =
      0.5 * (information + information.transpose());
  return SqrtInformationFromInformation<N>(symmetric, sqrt_information);
}

/// Whitened residual U * r (templated so that autodiff flows through it).
template <typename T, int N>
Eigen::Matrix<T, N, 1> Whiten(
    const Eigen::Matrix<double, N, N>& sqrt_information,
    const Eigen::Matrix<T, N, 1>& residual) {
  return sqrt_information.template cast<T>() * residual;
}

}  // namespace splam
