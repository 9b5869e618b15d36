// Marginal covariance blocks from a sparse information matrix with one CHOLMOD
// factorisation (thesis 5.5.4, eq. 5.54-5.56, done with a constrained
// ordering): the requested columns are ordered last (CAMD), H (= J^T J) is
// factored once as P H P^T = L L^T, and the marginal covariance is
// (L22 L22^T)^-1 with L22 the trailing k x k block of L. No solve touches the
// rest of L; the cost is one sparse Cholesky plus a k x k dense inverse.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

#include "factors/status.h"

namespace splam {

/// cov = H^-1 restricted to `columns` (rows and columns in that order;
/// columns must be distinct). `information_upper` is the n x n symmetric H
/// in compressed columns with sorted row indices; only its upper triangle
/// (row <= column) is read. Errors: a column out of range, a non-finite
/// entry, a rank-deficient or ill-conditioned H (reported, never returned
/// as garbage), CHOLMOD failures.
Status CholmodCovariance(
    const Eigen::SparseMatrix<double, Eigen::ColMajor, int>& information_upper,
    const std::vector<int>& columns, Eigen::MatrixXd* covariance);

}  // namespace splam
