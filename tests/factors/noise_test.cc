#include "factors/noise.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

// A dense information matrix with strong off-diagonal terms (correlation
// 0.8 between the first two coordinates): the case where L and L^T differ.
Eigen::Matrix3d DenseInformation() {
  Eigen::Matrix3d omega;
  omega << 4.0, 1.6, 0.3,  //
      1.6, 1.0, -0.2,      //
      0.3, -0.2, 2.0;
  return omega;
}

TEST(SqrtInformation, UpperFactorReproducesInformation) {
  const Eigen::Matrix3d omega = DenseInformation();
  Eigen::Matrix3d u;
  ASSERT_TRUE(SqrtInformationFromInformation<3>(omega, &u).ok());
  EXPECT_TRUE((u.transpose() * u).isApprox(omega, 1e-14));
  EXPECT_TRUE(u.isUpperTriangular(0.0)) << u;
  EXPECT_GT(u.diagonal().minCoeff(), 0.0);
}

TEST(Whiten, SquaredNormIsMahalanobisWithDenseInformation) {
  std::mt19937 rng(testing::kSeed);
  const Eigen::Matrix3d omega = DenseInformation();
  Eigen::Matrix3d u;
  ASSERT_TRUE(SqrtInformationFromInformation<3>(omega, &u).ok());
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d e(testing::Uniform(rng, -2, 2),
                            testing::Uniform(rng, -2, 2),
                            testing::Uniform(rng, -2, 2));
    const double mahalanobis = e.dot(omega * e);
    const Eigen::Vector3d r = Whiten<double, 3>(u, e);
    EXPECT_NEAR(r.squaredNorm(), mahalanobis, 1e-12 * (1.0 + mahalanobis))
        << "e = " << e.transpose();
  }
}

// Shows that the test above has teeth: whitening with the LOWER factor
// L = U^T (Ceres' pose_graph_2d example) gives e^T L^T L e != e^T Omega e for
// this Omega, so a Whiten() that used L would fail it.
TEST(Whiten, LowerFactorWouldGiveADifferentCost) {
  const Eigen::Matrix3d omega = DenseInformation();
  Eigen::Matrix3d u;
  ASSERT_TRUE(SqrtInformationFromInformation<3>(omega, &u).ok());
  const Eigen::Matrix3d l = u.transpose();
  ASSERT_TRUE((l * l.transpose()).isApprox(omega, 1e-14));
  const Eigen::Vector3d e(1.0, -1.0, 0.5);
  const double mahalanobis = e.dot(omega * e);
  const double with_upper = (u * e).squaredNorm();
  const double with_lower = (l * e).squaredNorm();
  EXPECT_NEAR(with_upper, mahalanobis, 1e-12);
  EXPECT_GT(std::abs(with_lower - mahalanobis), 0.1 * mahalanobis)
      << "L e = " << (l * e).transpose() << ", Mahalanobis " << mahalanobis;
}

TEST(Whiten, DiagonalInformationCannotTellLFromLTranspose) {
  // Why the tests above use a dense Omega: with a diagonal one U = L.
  Eigen::Matrix3d u;
  ASSERT_TRUE(
      SqrtInformationFromInformation<3>(
          Eigen::Vector3d(4.0, 9.0, 16.0).asDiagonal().toDenseMatrix(), &u)
          .ok());
  EXPECT_TRUE(u.isApprox(u.transpose()));
  EXPECT_TRUE(
      u.isApprox(Eigen::Vector3d(2, 3, 4).asDiagonal().toDenseMatrix()));
}

TEST(Whiten, AutodiffFlowsThroughTheSqrtInformation) {
  using Jet = ceres::Jet<double, 2>;
  Eigen::Matrix2d omega;
  omega << 2.0, -0.7, -0.7, 1.0;
  Eigen::Matrix2d u;
  ASSERT_TRUE(SqrtInformationFromInformation<2>(omega, &u).ok());
  const Eigen::Matrix<Jet, 2, 1> e(Jet(0.3, 0), Jet(-0.4, 1));
  const Eigen::Matrix<Jet, 2, 1> r = Whiten<Jet, 2>(u, e);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 2; ++col) {
      EXPECT_DOUBLE_EQ(r(row).v[col], u(row, col));
    }
  }
}

TEST(SqrtInformation, FromCovarianceWhitensWithTheInverse) {
  std::mt19937 rng(testing::kSeed);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3d sigma = testing::RandomSpd<3>(rng);
    Eigen::Matrix3d u;
    ASSERT_TRUE(SqrtInformationFromCovariance<3>(sigma, &u).ok());
    EXPECT_TRUE((u.transpose() * u * sigma)
                    .isApprox(Eigen::Matrix3d::Identity(), 1e-10));
    const Eigen::Vector3d e(0.2, -0.5, 1.5);
    const double expected = e.dot(sigma.ldlt().solve(e));
    EXPECT_NEAR((u * e).squaredNorm(), expected, 1e-10 * expected);
  }
}

TEST(ValidateSpd, AcceptsSpdAndRoundoffAsymmetry) {
  Eigen::Matrix3d omega = DenseInformation();
  EXPECT_TRUE(ValidateSpd<3>(omega, "information").ok());
  omega(0, 1) += 1e-14;  // well inside the documented 1e-9 relative tolerance
  EXPECT_TRUE(ValidateSpd<3>(omega, "information").ok());
  EXPECT_TRUE(ValidateSpd<1>(Eigen::Matrix<double, 1, 1>(1e-12), "x").ok());
}

TEST(ValidateSpd, RejectsBadMatrices) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* name;
    Eigen::Matrix3d m;
  };
  std::vector<Case> cases;
  Eigen::Matrix3d m = DenseInformation();
  m(1, 1) = nan;
  cases.push_back({"NaN on the diagonal", m});
  m = DenseInformation();
  m(0, 2) = m(2, 0) = nan;
  cases.push_back({"NaN off the diagonal", m});
  m = DenseInformation();
  m(2, 2) = inf;
  cases.push_back({"+Inf", m});
  m = DenseInformation();
  m(0, 1) = m(1, 0) = -inf;
  cases.push_back({"-Inf", m});
  m = DenseInformation();
  m(0, 1) += 1e-3;
  cases.push_back({"asymmetric", m});
  m = DenseInformation();
  m(2, 0) = -m(2, 0);  // an LLT that reads only the lower half would pass
  cases.push_back({"asymmetric in the upper/lower halves", m});
  m << 1, 2, 0, 2, 1, 0, 0, 0, 1;  // eigenvalues 3, -1, 1
  cases.push_back({"indefinite", m});
  cases.push_back({"negative definite", -DenseInformation()});
  m << 1, 1, 0, 1, 1, 0, 0, 0, 1;  // eigenvalue 0: singular
  cases.push_back({"positive semi-definite", m});
  cases.push_back({"zero", Eigen::Matrix3d::Zero()});
  for (const Case& c : cases) {
    const Status s = ValidateSpd<3>(c.m, "information");
    EXPECT_FALSE(s.ok()) << c.name << ":\n" << c.m;
    EXPECT_NE(s.message().find("information"), std::string::npos)
        << c.name << ": " << s.message();
    Eigen::Matrix3d u = Eigen::Matrix3d::Constant(7.0);
    EXPECT_FALSE(SqrtInformationFromInformation<3>(c.m, &u).ok()) << c.name;
    EXPECT_FALSE(SqrtInformationFromCovariance<3>(c.m, &u).ok()) << c.name;
  }
}

TEST(ValidateSpd, NamesTheMatrixInTheMessage) {
  const Status s = ValidateSpd<2>(Eigen::Matrix2d::Zero(), "covariance");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("covariance"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("positive definite"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace splam
