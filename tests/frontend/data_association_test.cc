// Tests of frontend/data_association: the chi-square gate is applied at the
// right value, nearest neighbour wins, bad input is an error naming the
// feature, known association ignores the gate, exclusive association never
// gives one feature to two observations, and a line seen across the
// alpha = +-pi seam associates to the existing line (no duplicate feature).
#include "frontend/data_association.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "factors/angle.h"
#include "factors/line_factor.h"

namespace splam {
namespace {

// chi2 quantile for 2 DOF in closed form: 1 - exp(-x/2) = p.
double Gate2(double p) { return -2.0 * std::log(1.0 - p); }

AssociationCandidate Candidate(int id, const Eigen::Vector2d& nu,
                               const Eigen::Matrix2d& s) {
  AssociationCandidate c;
  c.feature_id = id;
  c.innovation = nu;
  c.innovation_covariance = s;
  return c;
}

TEST(DataAssociation, GateValueIsTheChiSquareQuantile) {
  AssociationOptions options;
  EXPECT_NEAR(AssociationGate(options, 2), Gate2(0.9999), 1e-9);
  EXPECT_NEAR(AssociationGate(options, 2), 18.420680743952367, 1e-9);
}

TEST(DataAssociation, AcceptsJustInsideAndRejectsJustOutsideTheGate) {
  AssociationOptions options;
  const double gate = Gate2(0.9999);
  // Off-diagonal S: d^2 is computed with S^-1, not with the diagonal.
  Eigen::Matrix2d s;
  s << 0.04, 0.01, 0.01, 0.02;
  Eigen::LLT<Eigen::Matrix2d> llt(s);
  const Eigen::Vector2d dir = Eigen::Vector2d(0.6, -0.8);
  for (double factor : {0.999, 1.001}) {
    // nu = L * u with |u|^2 = factor * gate gives nu^T S^-1 nu = |u|^2.
    const Eigen::Vector2d nu = llt.matrixL() * (dir * std::sqrt(factor * gate));
    Association a;
    ASSERT_TRUE(
        AssociateNearestNeighbour({Candidate(7, nu, s)}, options, &a).ok());
    EXPECT_NEAR(a.mahalanobis_sq, factor * gate, 1e-9);
    EXPECT_NEAR(a.gate, gate, 1e-9);
    if (factor < 1.0) {
      EXPECT_FALSE(a.is_new);
      EXPECT_EQ(a.feature_id, 7);
      EXPECT_EQ(a.candidate_index, 0);
    } else {
      EXPECT_TRUE(a.is_new);
      EXPECT_EQ(a.feature_id, -1);
    }
  }
}

TEST(DataAssociation, GateProbabilityIsHonoured) {
  AssociationOptions options;
  options.gate_probability = 0.95;
  const double gate = Gate2(0.95);  // 5.99
  Association a;
  const Eigen::Vector2d nu(std::sqrt(gate) * 1.01, 0.0);
  ASSERT_TRUE(AssociateNearestNeighbour(
                  {Candidate(1, nu, Eigen::Matrix2d::Identity())}, options, &a)
                  .ok());
  EXPECT_TRUE(a.is_new);
  options.gate_probability = 0.9999;
  ASSERT_TRUE(AssociateNearestNeighbour(
                  {Candidate(1, nu, Eigen::Matrix2d::Identity())}, options, &a)
                  .ok());
  EXPECT_FALSE(a.is_new);
}

TEST(DataAssociation, OneDimensionalInnovationUsesOneDof) {
  AssociationOptions options;
  AssociationCandidate c;
  c.feature_id = 3;
  c.innovation = Eigen::VectorXd::Constant(1, 3.8);  // 3.8^2 = 14.44
  c.innovation_covariance = Eigen::MatrixXd::Identity(1, 1);
  Association a;
  ASSERT_TRUE(AssociateNearestNeighbour({c}, options, &a).ok());
  // chi2(0.9999, 1) = 15.137 > 14.44 (while 2 DOF would give 18.42).
  EXPECT_NEAR(a.gate, 15.1367052, 1e-5);
  EXPECT_FALSE(a.is_new);
}

TEST(DataAssociation, NearestInMahalanobisNotEuclideanWins) {
  AssociationOptions options;
  // Candidate 1 is Euclidean-closer but has a tight covariance.
  const auto c1 = Candidate(1, Eigen::Vector2d(0.3, 0.0),
                            0.01 * Eigen::Matrix2d::Identity());  // d2 = 9
  const auto c2 = Candidate(2, Eigen::Vector2d(0.5, 0.0),
                            1.0 * Eigen::Matrix2d::Identity());  // d2 = .25
  Association a;
  ASSERT_TRUE(AssociateNearestNeighbour({c1, c2}, options, &a).ok());
  EXPECT_FALSE(a.is_new);
  EXPECT_EQ(a.feature_id, 2);
  EXPECT_EQ(a.candidate_index, 1);
  EXPECT_NEAR(a.mahalanobis_sq, 0.25, 1e-12);
}

TEST(DataAssociation, NoCandidatesIsANewFeature) {
  Association a;
  ASSERT_TRUE(AssociateNearestNeighbour({}, AssociationOptions(), &a).ok());
  EXPECT_TRUE(a.is_new);
  EXPECT_EQ(a.candidate_index, -1);
}

TEST(DataAssociation, BadCandidateIsAnErrorNamingTheFeatureAndKeepsResult) {
  Association a;
  a.feature_id = 99;
  a.is_new = false;
  Eigen::Matrix2d not_pd;
  not_pd << 1.0, 2.0, 2.0, 1.0;
  Status s = AssociateNearestNeighbour(
      {Candidate(42, Eigen::Vector2d(0.1, 0.1), not_pd)}, AssociationOptions(),
      &a);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("feature id 42"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("positive definite"), std::string::npos);
  EXPECT_EQ(a.feature_id, 99);
  EXPECT_FALSE(a.is_new);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  s = AssociateNearestNeighbour(
      {Candidate(5, Eigen::Vector2d(nan, 0.0), Eigen::Matrix2d::Identity())},
      AssociationOptions(), &a);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("NaN"), std::string::npos) << s.message();

  AssociationCandidate wrong_size;
  wrong_size.feature_id = 6;
  wrong_size.innovation = Eigen::Vector2d(0.1, 0.1);
  wrong_size.innovation_covariance = Eigen::Matrix3d::Identity();
  s = AssociateNearestNeighbour({wrong_size}, AssociationOptions(), &a);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("size"), std::string::npos) << s.message();

  AssociationOptions bad;
  bad.gate_probability = 1.0;
  s = AssociateNearestNeighbour({}, bad, &a);
  EXPECT_FALSE(s.ok());
}

TEST(DataAssociation, KnownAssociationIgnoresTheGate) {
  const auto far = Candidate(4, Eigen::Vector2d(100.0, 0.0),
                             Eigen::Matrix2d::Identity());  // d2 = 1e4
  const auto near =
      Candidate(8, Eigen::Vector2d(0.0, 0.1), Eigen::Matrix2d::Identity());
  Association a;
  ASSERT_TRUE(AssociateKnown(4, {near, far}, AssociationOptions(), &a).ok());
  EXPECT_FALSE(a.is_new);
  EXPECT_EQ(a.feature_id, 4);
  EXPECT_EQ(a.candidate_index, 1);
  EXPECT_NEAR(a.mahalanobis_sq, 1e4, 1e-6);
  ASSERT_TRUE(AssociateKnown(5, {near, far}, AssociationOptions(), &a).ok());
  EXPECT_TRUE(a.is_new);
}

TEST(DataAssociation, ExclusiveNeverGivesOneFeatureToTwoObservations) {
  const Eigen::Matrix2d s = Eigen::Matrix2d::Identity();
  // Both observations are closest to feature 1; observation 0 is closer to it.
  std::vector<std::vector<AssociationCandidate>> cands = {
      {Candidate(1, Eigen::Vector2d(0.1, 0), s),
       Candidate(2, Eigen::Vector2d(2.0, 0), s)},
      {Candidate(1, Eigen::Vector2d(0.5, 0), s),
       Candidate(2, Eigen::Vector2d(1.0, 0), s)},
      {Candidate(1, Eigen::Vector2d(0.2, 0), s)},  // only feature 1: taken
      {}};
  std::vector<Association> out;
  ASSERT_TRUE(
      AssociateNearestNeighbourExclusive(cands, AssociationOptions(), &out)
          .ok());
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].feature_id, 1);
  EXPECT_EQ(out[1].feature_id, 2);
  EXPECT_NEAR(out[1].mahalanobis_sq, 1.0, 1e-12);
  EXPECT_TRUE(out[2].is_new);
  EXPECT_TRUE(out[2].ambiguous);
  EXPECT_TRUE(out[3].is_new);
  EXPECT_FALSE(out[3].ambiguous);
}

// A wall whose world normal points at alpha ~ +pi is seen from a robot with
// heading ~ 0: the measured robot-frame alpha can land on -pi + eps while the
// prediction is +pi - eps. With the innovation wrapped it is one feature.
TEST(DataAssociation, LineAcrossThePiSeamAssociatesToTheExistingLine) {
  const Eigen::Vector3d pose(0.0, 0.0, 0.0);
  const Eigen::Vector2d line_w(kPi - 0.002, 3.0);
  const Eigen::Vector2d h = ObserveLine(pose, line_w);
  ASSERT_GT(h(0), kPi - 0.01);
  // Measurement 0.004 rad away, across the seam.
  const Eigen::Vector2d z(WrapAngle(h(0) + 0.004), 3.01);
  ASSERT_LT(z(0), -kPi + 0.01);
  Eigen::Matrix2d s;
  s << 1e-4, 0.0, 0.0, 1e-3;  // sigma_alpha = 0.01 rad, sigma_d = 0.032 m

  const Eigen::Vector2d raw = z - h;
  const Eigen::Vector2d wrapped(WrapAngle(z(0) - h(0)), z(1) - h(1));
  EXPECT_NEAR(wrapped(0), 0.004, 1e-9);

  Association a;
  ASSERT_TRUE(AssociateNearestNeighbour({Candidate(11, wrapped, s)},
                                        AssociationOptions(), &a)
                  .ok());
  EXPECT_FALSE(a.is_new);
  EXPECT_EQ(a.feature_id, 11);
  EXPECT_NEAR(a.mahalanobis_sq, 0.004 * 0.004 / 1e-4 + 0.01 * 0.01 / 1e-3,
              1e-6);
  // The unwrapped innovation (~2 pi) would start a duplicate line.
  ASSERT_TRUE(AssociateNearestNeighbour({Candidate(11, raw, s)},
                                        AssociationOptions(), &a)
                  .ok());
  EXPECT_TRUE(a.is_new);
}

}  // namespace
}  // namespace splam
