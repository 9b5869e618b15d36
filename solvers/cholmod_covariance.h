// Marginal covariance blocks from a sparse Jacobian with one CHOLMOD
// factorisation (thesis 5.5.4, eq. 5.54-5.56, done with a constrained
// ordering): the requested columns are ordered last (CAMD), H = J^T J is
// factored once as P H P^T = L L^T, and the marginal covariance is
// (L22 L22^T)^-1 with L22 the trailing k x k block of L. No solve touches the
// rest of L; the cost is one sparse Cholesky plus a k x k dense inverse.
#pragma once

#include <ceres/crs_matrix.h>

#include <Eigen/Core>
#include <vector>

// Columns must be distinct.

#include "factors/status.h"

namespace splam {

/// cov = (J^T J)^-1 restricted to `columns` (rows and columns in that order).
/// Errors: a rank-deficient or ill-conditioned J^T J (reported, never
/// returned as garbage), CHOLMOD failures.
Status CholmodCovariance(const ceres::CRSMatrix& jacobian,
                         const std::vector<int>& columns,
                         Eigen::MatrixXd* covariance);

}  // namespace splam
