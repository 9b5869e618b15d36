// CholmodCovariance on its own: the trailing-block inverse against a dense
// inverse on random sparse information matrices large enough for the
// recursive dense kernels (k > 48), and its errors.
#include "solvers/cholmod_covariance.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace splam {
namespace {

using SparseH = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// A random sparse SPD matrix: a chain (like odometry) plus random couplings
// (like landmark observations), made diagonally dominant.
Eigen::MatrixXd RandomInformation(int n, int couplings, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, n - 1);
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) h(i, i + 1) = h(i + 1, i) = u(rng);
  for (int c = 0; c < couplings; ++c) {
    const int a = pick(rng);
    const int b = pick(rng);
    if (a != b) h(a, b) = h(b, a) = u(rng);
  }
  for (int i = 0; i < n; ++i) {
    h(i, i) = h.row(i).cwiseAbs().sum() + 0.5 + std::abs(u(rng));
  }
  return h;
}

SparseH Upper(const Eigen::MatrixXd& h) {
  const Eigen::MatrixXd upper = h.triangularView<Eigen::Upper>();
  return upper.sparseView();
}

// Requested columns in a shuffled order (the output follows the request).
std::vector<int> ShuffledColumns(int n, int k, uint32_t seed) {
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(all.begin(), all.end(), rng);
  all.resize(k);
  return all;
}

TEST(CholmodCovarianceTest, MatchesTheDenseInverseForLargeRequests) {
  // k = 49 (one halving), 151 (uneven halves, three levels), 300.
  for (int k : {1, 7, 49, 151, 300}) {
    const int n = 420;
    const Eigen::MatrixXd h = RandomInformation(n, 900, 11 + k);
    const std::vector<int> columns = ShuffledColumns(n, k, 5 + k);
    Eigen::MatrixXd cov;
    Status st = CholmodCovariance(Upper(h), columns, &cov);
    ASSERT_TRUE(st.ok()) << st.message();
    const Eigen::MatrixXd inverse =
        h.llt().solve(Eigen::MatrixXd::Identity(n, n));
    Eigen::MatrixXd expected(k, k);
    for (int r = 0; r < k; ++r) {
      for (int c = 0; c < k; ++c)
        expected(r, c) = inverse(columns[r], columns[c]);
    }
    ASSERT_EQ(cov.rows(), k);
    EXPECT_LT((cov - expected).norm(), 1e-10 * expected.norm()) << "k = " << k;
    EXPECT_LT((cov - cov.transpose()).norm(), 1e-14 * cov.norm())
        << "k = " << k;
  }
}

TEST(CholmodCovarianceTest, EntriesBelowTheDiagonalAreNotRead) {
  const int n = 120;
  const Eigen::MatrixXd h = RandomInformation(n, 200, 3);
  const std::vector<int> columns = ShuffledColumns(n, 60, 4);
  Eigen::MatrixXd from_upper, from_full;
  ASSERT_TRUE(CholmodCovariance(Upper(h), columns, &from_upper).ok());
  // Garbage below the diagonal: ignored.
  Eigen::MatrixXd corrupted = h;
  corrupted.triangularView<Eigen::StrictlyLower>().setConstant(1e6);
  SparseH full = corrupted.sparseView();
  ASSERT_TRUE(CholmodCovariance(full, columns, &from_full).ok());
  EXPECT_LT((from_full - from_upper).norm(), 1e-14 * from_upper.norm());
}

TEST(CholmodCovarianceTest, BadInformationIsAClearError) {
  const int n = 60;
  const Eigen::MatrixXd h = RandomInformation(n, 80, 9);
  Eigen::MatrixXd cov;
  // A column out of range.
  Status st = CholmodCovariance(Upper(h), {0, n}, &cov);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("column out of range"), std::string::npos)
      << st.message();
  // A non-finite entry.
  for (double bad : {std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    Eigen::MatrixXd with_bad = h;
    with_bad(3, 4) = with_bad(4, 3) = bad;
    st = CholmodCovariance(Upper(with_bad), {0, 1}, &cov);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.message().find("non-finite"), std::string::npos)
        << st.message();
  }
  // Singular: a variable with no information (a zero row and column).
  Eigen::MatrixXd singular = h;
  singular.row(17).setZero();
  singular.col(17).setZero();
  st = CholmodCovariance(Upper(singular), {0, 17}, &cov);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("rank deficient"), std::string::npos)
      << st.message();
  // Indefinite.
  Eigen::MatrixXd indefinite = h;
  indefinite(5, 5) = -1.0;
  st = CholmodCovariance(Upper(indefinite), {5}, &cov);
  EXPECT_FALSE(st.ok());
  // Not square.
  SparseH wide(4, 5);
  st = CholmodCovariance(wide, {0}, &cov);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("not square"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace splam
