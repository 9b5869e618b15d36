#include "solvers/cholmod_covariance.h"

#include <cholmod.h>

#include <cmath>
#include <sstream>

namespace splam {
namespace {

// RAII for CHOLMOD's common workspace and objects.
struct Cholmod {
  cholmod_common common;
  Cholmod() { cholmod_start(&common); }
  ~Cholmod() { cholmod_finish(&common); }
};

// Below this size the dense kernels call Eigen directly.
constexpr Eigen::Index kDenseBase = 48;

// l := l^-1 for lower-triangular l (the strict upper part is not read and
// is left as it was). Recursive halving makes the work two triangular
// matrix products per level, n^3 / 3 flops in all, where solving
// against the identity takes n^3.
void InvertLowerInPlace(Eigen::Ref<Eigen::MatrixXd> l) {
  const Eigen::Index n = l.rows();
  if (n <= kDenseBase) {
    Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(n, n);
    l.triangularView<Eigen::Lower>().solveInPlace(inverse);
    l.triangularView<Eigen::Lower>() = inverse;
    return;
  }
  // [A 0; B C]^-1 = [A^-1 0; -C^-1 B A^-1  C^-1].
  const Eigen::Index h = n / 2;
  auto a = l.topLeftCorner(h, h);
  auto b = l.bottomLeftCorner(n - h, h);
  auto c = l.bottomRightCorner(n - h, n - h);
  InvertLowerInPlace(a);
  InvertLowerInPlace(c);
  const Eigen::MatrixXd b_a = b * a.triangularView<Eigen::Lower>();
  b.noalias() = -(c.triangularView<Eigen::Lower>() * b_a);
}

// Lower triangle of out := x^T x for lower-triangular x (x's strict upper
// part is not read; out's strict upper part is unspecified). n^3 / 3 flops
// by the same halving, where the general product takes 2 n^3.
void LowerGram(const Eigen::Ref<const Eigen::MatrixXd>& x,
               Eigen::Ref<Eigen::MatrixXd> out) {
  const Eigen::Index n = x.rows();
  if (n <= kDenseBase) {
    const Eigen::MatrixXd xl = x.triangularView<Eigen::Lower>();
    out.noalias() = xl.transpose() * xl;
    return;
  }
  // x = [P 0; Q R]: x^T x = [P^T P + Q^T Q, .; R^T Q, R^T R].
  const Eigen::Index h = n / 2;
  const auto p = x.topLeftCorner(h, h);
  const auto q = x.bottomLeftCorner(n - h, h);
  const auto r = x.bottomRightCorner(n - h, n - h);
  LowerGram(p, out.topLeftCorner(h, h));
  out.topLeftCorner(h, h).selfadjointView<Eigen::Lower>().rankUpdate(
      q.transpose());
  out.bottomLeftCorner(n - h, h).noalias() =
      r.triangularView<Eigen::Lower>().transpose() * q;
  LowerGram(r, out.bottomRightCorner(n - h, n - h));
}

}  // namespace

Status CholmodCovariance(
    const Eigen::SparseMatrix<double, Eigen::ColMajor, int>& information_upper,
    const std::vector<int>& columns, Eigen::MatrixXd* covariance) {
  const int n = static_cast<int>(information_upper.cols());
  if (information_upper.rows() != n) {
    return Status::Error(
        "CholmodCovariance: the information matrix is not square");
  }
  for (int c : columns) {
    if (c < 0 || c >= n) {
      return Status::Error("CholmodCovariance: column out of range");
    }
  }
  if (n == 0 || columns.empty()) {
    covariance->resize(static_cast<int>(columns.size()),
                       static_cast<int>(columns.size()));
    covariance->setZero();
    return Status::Ok();
  }
  // A view of H that CHOLMOD reads as symmetric (stype 1: entries below the
  // diagonal are ignored). The caller assembles H blockwise from the
  // factors, which costs a fraction of evaluating J through
  // ceres::Problem::Evaluate and forming J^T J with cholmod_aat (24 + 10 ms
  // of 75 on victoria_park).
  Eigen::SparseMatrix<double, Eigen::ColMajor, int> compressed;
  const Eigen::SparseMatrix<double, Eigen::ColMajor, int>* upper =
      &information_upper;
  if (!information_upper.isCompressed()) {
    compressed = information_upper;
    compressed.makeCompressed();
    upper = &compressed;
  }
  for (int q = 0; q < upper->nonZeros(); ++q) {
    if (!std::isfinite(upper->valuePtr()[q])) {
      return Status::Error(
          "CholmodCovariance: the information matrix has a non-finite entry");
    }
  }
  Cholmod cm;
  cm.common.print = 0;
  cholmod_sparse hs;
  hs.nrow = n;
  hs.ncol = n;
  hs.nzmax = upper->nonZeros();
  // CHOLMOD's read-only inputs are not declared const.
  hs.p = const_cast<int*>(upper->outerIndexPtr());
  hs.i = const_cast<int*>(upper->innerIndexPtr());
  hs.nz = nullptr;
  hs.x = const_cast<double*>(upper->valuePtr());
  hs.z = nullptr;
  hs.stype = 1;
  hs.itype = CHOLMOD_INT;
  hs.xtype = CHOLMOD_REAL;
  hs.dtype = CHOLMOD_DOUBLE;
  hs.sorted = 1;
  hs.packed = 1;
  cholmod_sparse* h = &hs;
  // Order the requested columns last (CAMD with two constraint sets): with
  // P H P^T = L L^T, the marginal covariance of the trailing block is
  // (L22 L22^T)^-1 where L22 is L's trailing k x k block, so no solve
  // touches the rest of L.
  const int k = static_cast<int>(columns.size());
  std::vector<int> constraint(n, 0);
  for (int c : columns) constraint[c] = 1;
  std::vector<int> perm(n);
  if (!cholmod_camd(h, nullptr, 0, constraint.data(), perm.data(),
                    &cm.common)) {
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
  if (l == nullptr)
    return Status::Error("CholmodCovariance: cholmod_analyze failed");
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
                             /*to_packed=*/1, /*to_monotonic=*/1, l,
                             &cm.common)) {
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
  // (L22 L22^T)^-1 = L22^-T L22^-1: a triangular inverse and a triangular
  // Gram product, 2 k^3 / 3 flops where solving against the identity and a
  // general product took 3 k^3 (12 of 75 ms on victoria_park's k = 305).
  InvertLowerInPlace(l22);
  Eigen::MatrixXd lower(k, k);
  LowerGram(l22, lower);
  const Eigen::MatrixXd trailing = lower.selfadjointView<Eigen::Lower>();
  covariance->resize(k, k);
  for (int r = 0; r < k; ++r) {
    for (int c = 0; c < k; ++c) {
      (*covariance)(r, c) =
          trailing(position[columns[r]], position[columns[c]]);
    }
  }
  if (!covariance->allFinite()) {
    return Status::Error("CholmodCovariance: the covariance is not finite");
  }
  return Status::Ok();
}

}  // namespace splam
