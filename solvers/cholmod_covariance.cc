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
  // Order the requested columns last (CAMD with two constraint sets): with
  // P H P^T = L L^T, the marginal covariance of the trailing block is
  // (L22 L22^T)^-1 where L22 is L's trailing k x k block, so no solve
  // touches the rest of L.
  const int k = static_cast<int>(columns.size());
  // H = A A^T formed explicitly and stored as its upper triangle: ordering
  // and factoring the symmetric H avoids cholmod_camd's A*A' path (which
  // wrote into freed workspace under valgrind for wide A).
  cholmod_sparse* aat = cholmod_aat(&a, nullptr, 0, /*mode=*/1, &cm.common);
  if (aat == nullptr) return Status::Error("CholmodCovariance: cholmod_aat failed");
  cholmod_sparse* h = cholmod_copy(aat, /*stype=*/1, /*mode=*/1, &cm.common);
  cholmod_free_sparse(&aat, &cm.common);
  if (h == nullptr) return Status::Error("CholmodCovariance: cholmod_copy failed");
  struct FreeH {
    cholmod_sparse** h;
    cholmod_common* c;
    ~FreeH() { cholmod_free_sparse(h, c); }
  } free_h{&h, &cm.common};
  std::vector<int> constraint(n, 0);
  for (int c : columns) constraint[c] = 1;
  std::vector<int> perm(n);
  if (!cholmod_camd(h, nullptr, 0, constraint.data(), perm.data(), &cm.common)) {
    return Status::Error("CholmodCovariance: cholmod_camd failed");
  }
  cm.common.nmethods = 1;
  cm.common.method[0].ordering = CHOLMOD_GIVEN;
  cm.common.postorder = 0;  // keep the requested block at the end
  // Simplicial L L^T: on victoria_park's {pose, 151 landmarks} request the
  // factorisation takes 40 ms simplicial against 83 ms supernodal (the
  // trailing block is dense, the rest very sparse), and L is read directly.
  cm.common.supernodal = CHOLMOD_SIMPLICIAL;
  cm.common.final_ll = 1;
  cholmod_factor* l = cholmod_analyze_p(h, perm.data(), nullptr, 0, &cm.common);
  if (l == nullptr) return Status::Error("CholmodCovariance: cholmod_analyze failed");
  const int ok = cholmod_factorize(h, l, &cm.common);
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
  // Simplicial L L^T, packed, to read the trailing block column by column.
  if (!cholmod_change_factor(CHOLMOD_REAL, /*to_ll=*/1, /*to_super=*/0,
                             /*to_packed=*/1, /*to_monotonic=*/1, l, &cm.common)) {
    cholmod_free_factor(&l, &cm.common);
    return Status::Error("CholmodCovariance: cholmod_change_factor failed");
  }
  const int* lp = static_cast<const int*>(l->p);
  const int* li = static_cast<const int*>(l->i);
  const double* lx = static_cast<const double*>(l->x);
  const int* lperm = static_cast<const int*>(l->Perm);
  const int first = n - k;
  Eigen::MatrixXd l22 = Eigen::MatrixXd::Zero(k, k);
  for (int j = first; j < n; ++j) {
    for (int q = lp[j]; q < lp[j + 1]; ++q) {
      if (li[q] >= first) l22(li[q] - first, j - first) = lx[q];
    }
  }
  // Position of each requested column in the trailing block.
  std::vector<int> position(n, -1);
  for (int t = first; t < n; ++t) position[lperm[t]] = t - first;
  cholmod_free_factor(&l, &cm.common);
  for (int c : columns) {
    if (position[c] < 0) {
      return Status::Error("CholmodCovariance: internal ordering error");
    }
  }
  // (L22 L22^T)^-1 = L22^-T L22^-1.
  const Eigen::MatrixXd l22_inv =
      l22.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(k, k));
  const Eigen::MatrixXd trailing = l22_inv.transpose() * l22_inv;
  covariance->resize(k, k);
  for (int r = 0; r < k; ++r) {
    for (int c = 0; c < k; ++c) {
      (*covariance)(r, c) = trailing(position[columns[r]], position[columns[c]]);
    }
  }
  if (!covariance->allFinite()) {
    return Status::Error("CholmodCovariance: the covariance is not finite");
  }
  return Status::Ok();
}

}  // namespace splam
