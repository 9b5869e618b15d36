#include "factors/gaussian_prior_factor.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "factors/manifold.h"
#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::kNearPi;
using testing::kTestPi;
using testing::Uniform;

constexpr int kNumProbes = 200;
constexpr int kSize = 8;  // pose (3) + point (2) + pose (3)

std::vector<PriorBlock> PosePointPoseBlocks() {
  return {PriorBlock{3, 2}, PriorBlock{2, -1}, PriorBlock{3, 2}};
}

struct Sample {
  Eigen::Vector3d pose_1;
  Eigen::Vector2d point;
  Eigen::Vector3d pose_2;
  Eigen::VectorXd x0;
  Eigen::MatrixXd information;
  Eigen::MatrixXd sqrt_information;

  std::vector<const double*> Params() const {
    return {pose_1.data(), point.data(), pose_2.data()};
  }
  Eigen::VectorXd Stacked() const {
    Eigen::VectorXd x(kSize);
    x << pose_1, point, pose_2;
    return x;
  }
};

// Headings from RandomAngle (half at +-(pi - 1e-3)); x0 within 0.05 rad of x
// for even samples, so the raw heading difference crosses the seam when x is
// near it, and anywhere for odd samples.
Sample RandomSample(std::mt19937& rng, int i) {
  Sample s;
  s.pose_1 = testing::RandomPose(rng, i);
  s.point = Eigen::Vector2d(Uniform(rng, -10, 10), Uniform(rng, -10, 10));
  s.pose_2 = testing::RandomPose(rng, i + 1);
  s.x0 = s.Stacked();
  for (int k = 0; k < kSize; ++k) s.x0(k) += testing::Gaussian(rng, 0.3);
  for (int k : {2, 7}) {
    const double error = (i % 2 == 0)
                             ? testing::Gaussian(rng, 0.02)
                             : Uniform(rng, -(kTestPi - 0.1), kTestPi - 0.1);
    s.x0(k) = std::remainder(s.Stacked()(k) + error, 2.0 * kTestPi);
  }
  s.information = testing::RandomSpd<kSize>(rng);
  s.sqrt_information =
      Eigen::LLT<Eigen::MatrixXd>(s.information).matrixU().toDenseMatrix();
  return s;
}

std::unique_ptr<GaussianPriorFactor> MakePrior(const Sample& s) {
  Status status;
  auto prior = GaussianPriorFactor::Create(PosePointPoseBlocks(), s.x0,
                                           s.sqrt_information, &status);
  EXPECT_TRUE(status.ok()) << status.message();
  EXPECT_NE(prior, nullptr);
  return prior;
}

// x (-) x0 by hand: plain differences, headings reduced with remainder().
Eigen::VectorXd ExpectedDelta(const Sample& s) {
  Eigen::VectorXd delta = s.Stacked() - s.x0;
  for (int k : {2, 7}) delta(k) = std::remainder(delta(k), 2.0 * kTestPi);
  return delta;
}

TEST(GaussianPriorFactor, ShapeFollowsTheBlocks) {
  std::mt19937 rng(testing::kSeed);
  const auto prior = MakePrior(RandomSample(rng, 0));
  ASSERT_NE(prior, nullptr);
  EXPECT_EQ(prior->num_residuals(), kSize);
  EXPECT_EQ(prior->parameter_block_sizes(), (std::vector<int32_t>{3, 2, 3}));
}

TEST(GaussianPriorFactor, ResidualIsSqrtInformationTimesWrappedDelta) {
  std::mt19937 rng(testing::kSeed);
  int crossed = 0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Sample s = RandomSample(rng, i);
    const auto prior = MakePrior(s);
    ASSERT_NE(prior, nullptr);
    const Eigen::VectorXd delta = ExpectedDelta(s);
    const Eigen::VectorXd expected = s.sqrt_information * delta;
    const Eigen::VectorXd r = testing::EvaluateResidual(*prior, s.Params());
    EXPECT_LT((r - expected).lpNorm<Eigen::Infinity>(), 1e-9)
        << "sample " << i << "\nr        " << r.transpose() << "\nexpected "
        << expected.transpose();
    EXPECT_NEAR(r.squaredNorm(), delta.dot(s.information * delta),
                1e-9 * (1.0 + r.squaredNorm()));
    for (int k : {2, 7}) {
      if (std::abs(s.Stacked()(k) - s.x0(k)) > kTestPi &&
          std::abs(delta(k)) < 0.2) {
        ++crossed;
      }
    }
  }
  EXPECT_GE(crossed, 20);
}

TEST(GaussianPriorFactor, HeadingDeltaAcrossTheSeamIsSmall) {
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(3);
  x0(2) = kNearPi;
  Status status;
  const auto prior = GaussianPriorFactor::Create(
      {PriorBlock{3, 2}}, x0, Eigen::MatrixXd::Identity(3, 3), &status);
  ASSERT_TRUE(status.ok()) << status.message();
  const Eigen::Vector3d x(0.0, 0.0, -kNearPi);
  const Eigen::VectorXd r = testing::EvaluateResidual(*prior, {x.data()});
  EXPECT_NEAR(r(2), 2e-3, 1e-12);
}

TEST(GaussianPriorFactor, JacobiansMatchNumericDifferentiation) {
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold se2;
  double worst = 0.0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Sample s = RandomSample(rng, i);
    const auto prior = MakePrior(s);
    ASSERT_NE(prior, nullptr);
    EXPECT_TRUE(testing::JacobiansMatchNumeric(*prior, s.Params(),
                                               {&se2, nullptr, &se2}, &worst))
        << "sample " << i;
  }
  RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
}

TEST(GaussianPriorFactor, JacobiansAreTheSqrtInformationColumns) {
  std::mt19937 rng(testing::kSeed);
  const Sample s = RandomSample(rng, 1);
  const auto prior = MakePrior(s);
  ASSERT_NE(prior, nullptr);
  using RowMajor =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor j0(kSize, 3), j2(kSize, 3);
  double* jacobians[3] = {j0.data(), nullptr, j2.data()};  // skip the point
  Eigen::VectorXd r(kSize);
  ASSERT_TRUE(prior->Evaluate(s.Params().data(), r.data(), jacobians));
  EXPECT_EQ(Eigen::MatrixXd(j0), s.sqrt_information.leftCols(3));
  EXPECT_EQ(Eigen::MatrixXd(j2), s.sqrt_information.rightCols(3));
}

TEST(GaussianPriorFactor, CreateRejectsBadInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(kSize);
  const Eigen::MatrixXd u = Eigen::MatrixXd::Identity(kSize, kSize);
  struct Case {
    const char* name;
    std::vector<PriorBlock> blocks;
    Eigen::VectorXd x0;
    Eigen::MatrixXd u;
  };
  std::vector<Case> cases = {
      {"no blocks", {}, Eigen::VectorXd(0), Eigen::MatrixXd(0, 0)},
      {"x0 too short", PosePointPoseBlocks(), Eigen::VectorXd::Zero(7), u},
      {"x0 too long", PosePointPoseBlocks(), Eigen::VectorXd::Zero(9), u},
      {"U too small", PosePointPoseBlocks(), x0,
       Eigen::MatrixXd::Identity(7, 7)},
      {"U not square", PosePointPoseBlocks(), x0,
       Eigen::MatrixXd::Identity(kSize, 7)},
      {"U with more rows than coordinates", PosePointPoseBlocks(), x0,
       Eigen::MatrixXd::Identity(kSize + 1, kSize)},
      {"block of size 0",
       {PriorBlock{3, 2}, PriorBlock{0, -1}, {5, -1}},
       x0,
       u},
      {"negative block size", {PriorBlock{-3, -1}, PriorBlock{11, -1}}, x0, u},
      {"angle index past the block",
       {PriorBlock{3, 3}, PriorBlock{2, -1}, PriorBlock{3, 2}},
       x0,
       u},
      {"angle index below -1",
       {PriorBlock{3, -2}, PriorBlock{2, -1}, PriorBlock{3, 2}},
       x0,
       u},
  };
  Eigen::VectorXd bad_x0 = x0;
  bad_x0(4) = nan;
  cases.push_back({"NaN in x0", PosePointPoseBlocks(), bad_x0, u});
  bad_x0(4) = inf;
  cases.push_back({"Inf in x0", PosePointPoseBlocks(), bad_x0, u});
  Eigen::MatrixXd bad_u = u;
  bad_u(2, 6) = nan;
  cases.push_back({"NaN in U", PosePointPoseBlocks(), x0, bad_u});
  bad_u(2, 6) = -inf;
  cases.push_back({"-Inf in U", PosePointPoseBlocks(), x0, bad_u});

  for (const Case& c : cases) {
    Status status;
    const auto prior =
        GaussianPriorFactor::Create(c.blocks, c.x0, c.u, &status);
    EXPECT_EQ(prior, nullptr) << c.name;
    EXPECT_FALSE(status.ok()) << c.name;
    EXPECT_FALSE(status.message().empty()) << c.name;
  }
  // And the same shapes with good values are accepted.
  Status status;
  EXPECT_NE(GaussianPriorFactor::Create(PosePointPoseBlocks(), x0, u, &status),
            nullptr);
  EXPECT_TRUE(status.ok()) << status.message();
  // A prior with relative information only keeps fewer rows than coordinates.
  const Eigen::MatrixXd wide = u.topRows(kSize - 3);
  const auto relative =
      GaussianPriorFactor::Create(PosePointPoseBlocks(), x0, wide, &status);
  ASSERT_NE(relative, nullptr) << status.message();
  EXPECT_EQ(relative->num_residuals(), kSize - 3);
}

}  // namespace
}  // namespace splam
