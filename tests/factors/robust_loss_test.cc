#include "factors/robust_loss.h"

#include <gtest/gtest.h>

#include <cmath>

namespace splam {
namespace {

TEST(RobustLossTest, ParsesEveryKindAndItsScale) {
  LossSpec s;
  ASSERT_TRUE(ParseLossSpec("none", &s).ok());
  EXPECT_EQ(s.kind, LossKind::kNone);
  EXPECT_FALSE(s.robust());
  ASSERT_TRUE(ParseLossSpec("huber:1.5", &s).ok());
  EXPECT_EQ(s.kind, LossKind::kHuber);
  EXPECT_DOUBLE_EQ(s.scale, 1.5);
  ASSERT_TRUE(ParseLossSpec("cauchy", &s).ok());
  EXPECT_EQ(s.kind, LossKind::kCauchy);
  EXPECT_DOUBLE_EQ(s.scale, 1.0);
  ASSERT_TRUE(ParseLossSpec("dcs:11.34", &s).ok());
  EXPECT_EQ(s.kind, LossKind::kDcs);
  EXPECT_EQ(LossSpecText(s), "dcs:11.34");
}

TEST(RobustLossTest, BadSpecsAreErrorsThatNameTheSpec) {
  LossSpec s;
  s.kind = LossKind::kHuber;
  s.scale = 2.0;
  for (const char* bad : {"tukey", "huber:", "huber:-1", "huber:0",
                          "cauchy:nan", "dcs:1x", "none:1", ""}) {
    const Status st = ParseLossSpec(bad, &s);
    EXPECT_FALSE(st.ok()) << bad;
    EXPECT_NE(st.message().find(std::string("'") + bad + "'"),
              std::string::npos)
        << st.message();
  }
  // A rejected spec leaves the output untouched.
  EXPECT_EQ(s.kind, LossKind::kHuber);
  EXPECT_DOUBLE_EQ(s.scale, 2.0);
}

// rho' and rho'' against central differences of rho, for every kind, on both
// sides of each kernel's knee.
TEST(RobustLossTest, DerivativesMatchNumericDifferentiation) {
  for (const char* text :
       {"none", "huber:1.3", "cauchy:0.7", "dcs:1", "dcs:11.34"}) {
    LossSpec spec;
    ASSERT_TRUE(ParseLossSpec(text, &spec).ok());
    for (double s : {0.05, 0.5, 0.99, 1.7, 4.0, 10.0, 30.0, 200.0}) {
      const double h = 1e-5 * std::max(1.0, s);
      double rho[3], plus[3], minus[3];
      EvaluateLoss(spec, s, rho);
      EvaluateLoss(spec, s + h, plus);
      EvaluateLoss(spec, s - h, minus);
      EXPECT_NEAR(rho[1], (plus[0] - minus[0]) / (2 * h), 1e-6)
          << text << " s=" << s;
      EXPECT_NEAR(rho[2], (plus[1] - minus[1]) / (2 * h), 1e-5)
          << text << " s=" << s;
    }
  }
}

TEST(RobustLossTest, DcsWeightIsTheSquaredScaleAndTheCostIsBounded) {
  const double phi = 2.0;
  DcsLoss loss(phi);
  double rho[3];
  for (double s : {0.0, 1.0, 2.0}) {  // inside phi: least squares
    loss.Evaluate(s, rho);
    EXPECT_DOUBLE_EQ(rho[0], s);
    EXPECT_DOUBLE_EQ(rho[1], 1.0);
  }
  for (double s : {2.5, 10.0, 1e3, 1e9}) {
    loss.Evaluate(s, rho);
    const double scale = 2 * phi / (phi + s);  // Agarwal et al.'s s_ij
    EXPECT_NEAR(rho[1], scale * scale, 1e-15);
    EXPECT_LT(rho[0], 3 * phi);
    EXPECT_GT(rho[0], phi);
  }
  // Continuous at the knee.
  double below[3], above[3];
  loss.Evaluate(phi * (1 - 1e-12), below);
  loss.Evaluate(phi * (1 + 1e-12), above);
  EXPECT_NEAR(below[0], above[0], 1e-9);
  EXPECT_NEAR(below[1], above[1], 1e-9);
}

TEST(RobustLossTest, MakeLossAgreesWithCeres) {
  LossSpec spec;
  ASSERT_TRUE(ParseLossSpec("cauchy:2", &spec).ok());
  ceres::CauchyLoss reference(2.0);
  double a[3], b[3];
  MakeLoss(spec)->Evaluate(7.0, a);
  reference.Evaluate(7.0, b);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(a[i], b[i]);
  ASSERT_TRUE(ParseLossSpec("none", &spec).ok());
  EXPECT_EQ(MakeLoss(spec), nullptr);
}

}  // namespace
}  // namespace splam
