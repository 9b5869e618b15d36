#include "solvers/cholmod_covariance.h"

#include <cholmod.h>

#include <sstream>

namespace splam {
namespace {

// RAII for CHOLMOD's common workspace and objects.
struct Cholmod {
  cholmod_common common;
  Cholmod() { cholmod_start(&common); }
  ~Cholmod() { cholmod_finish(&common); }
};

}  // namespace

Status CholmodCovariance(const ceres::CRSMatrix& jacobian,
                         const std::vector<int>& columns,
                         Eigen::MatrixXd* covariance) {
  const int n = jacobian.num_cols;
  const int m = jacobian.num_rows;
  for (int c : columns) {
    if (c < 0 || c >= n) {
      return Status::Error("CholmodCovariance: column out of range");
    }
  }
  if (n == 0 || columns.empty()) {
    covariance->resize(static_cast<int>(columns.size()), static_cast<int>(columns.size()));
    covariance->setZero();
    return Status::Ok();
  }
  Cholmod cm;
  cm.common.print = 0;
  // J in compressed rows is J^T in compressed columns: an n x m matrix A with
  // H = A A^T, which CHOLMOD factors directly (stype 0).
  cholmod_sparse a;
  a.nrow = n;
  a.ncol = m;
  a.nzmax = jacobian.values.size();
  std::vector<int> p(jacobian.rows.begin(), jacobian.rows.end());
  std::vector<int> i(jacobian.cols.begin(), jacobian.cols.end());
  std::vector<double> x(jacobian.values.begin(), jacobian.values.end());
  a.p = p.data();
  a.i = i.data();
  a.nz = nullptr;
  a.x = x.data();
  a.z = nullptr;
  a.stype = 0;
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_REAL;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  cholmod_factor* l = cholmod_analyze(&a, &cm.common);
  if (l == nullptr) return Status::Error("CholmodCovariance: cholmod_analyze failed");
  const int ok = cholmod_factorize(&a, l, &cm.common);
  if (!ok || cm.common.status == CHOLMOD_NOT_POSDEF || l->minor < l->n) {
    std::ostringstream os;
    os << "CholmodCovariance: the information matrix is rank deficient or "
          "ill-conditioned (not positive definite at column "
       << l->minor << " of " << n << "; is the gauge fixed?)";
    cholmod_free_factor(&l, &cm.common);
    return Status::Error(os.str());
  }
  const double rcond = cholmod_rcond(l, &cm.common);
  if (!(rcond > 1e-14)) {
    cholmod_free_factor(&l, &cm.common);
    std::ostringstream os;
    os << "CholmodCovariance: the information matrix is ill-conditioned "
          "(reciprocal condition estimate "
       << rcond << ")";
    return Status::Error(os.str());
  }
  const int k = static_cast<int>(columns.size());
  cholmod_dense* e = cholmod_zeros(n, k, CHOLMOD_REAL, &cm.common);
  double* ex = static_cast<double*>(e->x);
  for (int j = 0; j < k; ++j) ex[static_cast<size_t>(j) * n + columns[j]] = 1.0;
  cholmod_dense* sol = cholmod_solve(CHOLMOD_A, l, e, &cm.common);
  cholmod_free_dense(&e, &cm.common);
  cholmod_free_factor(&l, &cm.common);
  if (sol == nullptr) return Status::Error("CholmodCovariance: cholmod_solve failed");
  const double* sx = static_cast<const double*>(sol->x);
  covariance->resize(k, k);
  for (int c = 0; c < k; ++c) {
    for (int r = 0; r < k; ++r) {
      (*covariance)(r, c) = sx[static_cast<size_t>(c) * n + columns[r]];
    }
  }
  *covariance = 0.5 * (*covariance + covariance->transpose()).eval();
  cholmod_free_dense(&sol, &cm.common);
  if (!covariance->allFinite()) {
    return Status::Error("CholmodCovariance: the covariance is not finite");
  }
  return Status::Ok();
}

}  // namespace splam
