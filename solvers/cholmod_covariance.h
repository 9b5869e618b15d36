// Marginal covariance blocks from a sparse Jacobian with one CHOLMOD
// factorisation and column solves (thesis 5.5.4, eq. 5.54-5.56): factor
// H = J^T J = L L^T once, then solve H X = E for only the requested columns E.
// Cost: one sparse Cholesky plus k triangular solve pairs, instead of the
// dense or QR-based recovery of every block.
#pragma once

#include <ceres/crs_matrix.h>

#include <Eigen/Core>
#include <vector>

#include "factors/status.h"

namespace splam {

/// cov = (J^T J)^-1 restricted to `columns` (rows and columns in that order).
/// Errors: a rank-deficient or ill-conditioned J^T J (reported, never
/// returned as garbage), CHOLMOD failures.
Status CholmodCovariance(const ceres::CRSMatrix& jacobian,
                         const std::vector<int>& columns,
                         Eigen::MatrixXd* covariance);

}  // namespace splam
