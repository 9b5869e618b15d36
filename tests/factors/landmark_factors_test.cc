// Landmark factors (point, range-bearing, bearing-only, line): one typed test
// suite checks every factor's residual against an independently written model,
// its whitening with dense information and its Jacobians against numeric
// differentiation (STYLE.md rule 7); factor-specific cases follow.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "factors/bearing_factor.h"
#include "factors/line_factor.h"
#include "factors/manifold.h"
#include "factors/point_factor.h"
#include "factors/range_bearing_factor.h"
#include "tests/factors/factor_test_util.h"

namespace splam {
namespace {

using testing::AngleDiff;
using testing::Gaussian;
using testing::Homogeneous;
using testing::kNearPi;
using testing::kTestPi;
using testing::Uniform;

constexpr int kNumProbes = 200;

struct Case {
  Eigen::Vector3d T_w_a;
  Eigen::Vector2d landmark;  ///< p_w (x, y) or line_w (alpha, d).
  Eigen::VectorXd measurement;
};

// Heading error added to a true angle measurement: small (so the raw
// difference crosses the seam when the true angle is near it) for even
// groups of four samples, up to pi - 0.1 for odd groups.
double AngleMeasurementError(std::mt19937& rng, int i) {
  return ((i / 4) % 2 == 0) ? Gaussian(rng, 0.01)
                            : Uniform(rng, -(kTestPi - 0.1), kTestPi - 0.1);
}

double Wrap(double a) { return std::remainder(a, 2.0 * kTestPi); }

// A point seen from T_w_a at `range` and relative bearing RandomAngle(i): at
// +-(pi - 1e-3), i.e. right behind the robot, for half of the samples.
Eigen::Vector2d RandomPointAround(std::mt19937& rng, const Eigen::Vector3d& a,
                                  int i, double* range, double* bearing) {
  *range = Uniform(rng, 0.5, 10.0);
  *bearing = testing::RandomAngle(rng, i);
  return Eigen::Vector2d(a(0) + *range * std::cos(a(2) + *bearing),
                         a(1) + *range * std::sin(a(2) + *bearing));
}

struct PointTraits {
  static constexpr const char* kName = "Point";
  static constexpr int kDim = 2;
  static std::vector<int> AngleRows() { return {}; }
  static const ceres::Manifold* LandmarkManifold() { return nullptr; }

  static Case Sample(std::mt19937& rng, int i) {
    Case c;
    c.T_w_a = testing::RandomPose(rng, i + 1);
    double range, bearing;
    c.landmark = RandomPointAround(rng, c.T_w_a, i, &range, &bearing);
    c.measurement =
        Eigen::Vector2d(range * std::cos(bearing) + Gaussian(rng, 0.1),
                        range * std::sin(bearing) + Gaussian(rng, 0.1));
    return c;
  }
  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::VectorXd& z,
                                                     const Eigen::MatrixXd& u) {
    return PointFactor::Create(Eigen::Vector2d(z), Eigen::Matrix2d(u));
  }
  // h = T_w_a^-1 p_w with a 3x3 matrix inverse.
  static Eigen::VectorXd Expected(const Case& c) {
    const Eigen::Vector3d p_a =
        Homogeneous(c.T_w_a).inverse() * c.landmark.homogeneous();
    return p_a.head<2>() - c.measurement;
  }
};

struct RangeBearingTraits {
  static constexpr const char* kName = "RangeBearing";
  static constexpr int kDim = 2;
  static std::vector<int> AngleRows() { return {1}; }
  static const ceres::Manifold* LandmarkManifold() { return nullptr; }

  static Case Sample(std::mt19937& rng, int i) {
    Case c;
    c.T_w_a = testing::RandomPose(rng, i + 1);
    double range, bearing;
    c.landmark = RandomPointAround(rng, c.T_w_a, i, &range, &bearing);
    c.measurement =
        Eigen::Vector2d(range + Gaussian(rng, 0.05),
                        Wrap(bearing + AngleMeasurementError(rng, i)));
    return c;
  }
  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::VectorXd& z,
                                                     const Eigen::MatrixXd& u) {
    return RangeBearingFactor::Create(z(0), z(1), Eigen::Matrix2d(u));
  }
  static Eigen::VectorXd Expected(const Case& c) {
    const double dx = c.landmark(0) - c.T_w_a(0);
    const double dy = c.landmark(1) - c.T_w_a(1);
    return Eigen::Vector2d(
        std::hypot(dx, dy) - c.measurement(0),
        Wrap(std::atan2(dy, dx) - c.T_w_a(2) - c.measurement(1)));
  }
};

struct BearingTraits {
  static constexpr const char* kName = "Bearing";
  static constexpr int kDim = 1;
  static std::vector<int> AngleRows() { return {0}; }
  static const ceres::Manifold* LandmarkManifold() { return nullptr; }

  static Case Sample(std::mt19937& rng, int i) {
    Case c;
    c.T_w_a = testing::RandomPose(rng, i + 1);
    double range, bearing;
    c.landmark = RandomPointAround(rng, c.T_w_a, i, &range, &bearing);
    c.measurement = Eigen::VectorXd::Constant(
        1, Wrap(bearing + AngleMeasurementError(rng, i)));
    return c;
  }
  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::VectorXd& z,
                                                     const Eigen::MatrixXd& u) {
    return BearingFactor::Create(z(0), u(0, 0));
  }
  // Thesis eq. 3.28: atan2(y_t - y, x_t - x) - phi.
  static Eigen::VectorXd Expected(const Case& c) {
    const double h =
        std::atan2(c.landmark(1) - c.T_w_a(1), c.landmark(0) - c.T_w_a(0)) -
        c.T_w_a(2);
    return Eigen::VectorXd::Constant(1, Wrap(h - c.measurement(0)));
  }
};

// The line lies between the origin and the robot (thesis case 2) iff it cuts
// the segment origin -> robot: p(t) = t (x, y) meets n . p = d at
// t = d / (n . (x, y)), and case 2 is 0 < t < 1.
bool LineIsBetweenOriginAndRobot(const Eigen::Vector3d& a,
                                 const Eigen::Vector2d& line) {
  const double n_dot_t = a(0) * std::cos(line(0)) + a(1) * std::sin(line(0));
  if (n_dot_t == 0.0) return false;
  const double t = line(1) / n_dot_t;
  return t > 0.0 && t < 1.0;
}

// The thesis' two cases, written out separately (eq. 5.8 and 5.11).
Eigen::Vector2d ThesisLineObservation(const Eigen::Vector3d& a,
                                      const Eigen::Vector2d& line) {
  const double x = a(0), y = a(1), phi = a(2);
  const double alpha = line(0), d = line(1);
  if (!LineIsBetweenOriginAndRobot(a, line)) {
    return Eigen::Vector2d(alpha - phi,  // eq. 5.8
                           d - x * std::cos(alpha) - y * std::sin(alpha));
  }
  return Eigen::Vector2d(alpha - phi + kTestPi,  // eq. 5.11
                         -d + x * std::cos(alpha) + y * std::sin(alpha));
}

struct LineTraits {
  static constexpr const char* kName = "Line";
  static constexpr int kDim = 2;
  static std::vector<int> AngleRows() { return {0}; }
  static const ceres::Manifold* LandmarkManifold() {
    static const LineManifold manifold;
    return &manifold;
  }

  // Even samples: case 1 (d_r > 0), odd samples: case 2 (d_r < 0), both with
  // |d_r| >= 0.2 m, away from the flip at d_r = 0. The robot-frame alpha is at
  // +-(pi - 1e-3) for half of the samples of each branch.
  static Case Sample(std::mt19937& rng, int i) {
    const bool want_case_2 = (i % 2 == 1);
    const int j = i / 2;
    const double alpha_r = testing::RandomAngle(rng, j);
    Case c;
    for (;;) {
      c.T_w_a = testing::RandomPose(rng, j + 2);
      // case 1 observes alpha - theta, case 2 alpha - theta + pi.
      const double alpha =
          Wrap(alpha_r + c.T_w_a(2) + (want_case_2 ? kTestPi : 0.0));
      c.landmark = Eigen::Vector2d(alpha, Uniform(rng, 0.3, 10.0));
      const double d_r = c.landmark(1) - c.T_w_a(0) * std::cos(alpha) -
                         c.T_w_a(1) * std::sin(alpha);
      if (std::abs(d_r) >= 0.2 && (d_r < 0.0) == want_case_2) break;
    }
    const Eigen::Vector2d h = ThesisLineObservation(c.T_w_a, c.landmark);
    c.measurement = Eigen::Vector2d(Wrap(h(0) + AngleMeasurementError(rng, j)),
                                    h(1) + Gaussian(rng, 0.05));
    return c;
  }
  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::VectorXd& z,
                                                     const Eigen::MatrixXd& u) {
    return LineFactor::Create(Eigen::Vector2d(z), Eigen::Matrix2d(u));
  }
  static Eigen::VectorXd Expected(const Case& c) {
    const Eigen::Vector2d h = ThesisLineObservation(c.T_w_a, c.landmark);
    return Eigen::Vector2d(Wrap(h(0) - c.measurement(0)),
                           h(1) - c.measurement(1));
  }
};

// A dense information matrix (A A^T + 0.5 I) and its upper Cholesky factor U,
// U^T U = information, computed with Eigen directly.
Eigen::MatrixXd DenseSqrtInformation(std::mt19937& rng, int dim,
                                     Eigen::MatrixXd* information) {
  Eigen::MatrixXd a(dim, dim);
  for (int r = 0; r < dim; ++r)
    for (int c = 0; c < dim; ++c) a(r, c) = Uniform(rng, -1, 1);
  *information = a * a.transpose() + 0.5 * Eigen::MatrixXd::Identity(dim, dim);
  return Eigen::LLT<Eigen::MatrixXd>(*information).matrixU();
}

template <typename Traits>
class LandmarkFactorTest : public ::testing::Test {
 protected:
  static std::vector<const double*> Params(const Case& c) {
    return {c.T_w_a.data(), c.landmark.data()};
  }
};

struct TraitsName {
  template <typename T>
  static std::string GetName(int) {
    return T::kName;
  }
};

using FactorTraits = ::testing::Types<PointTraits, RangeBearingTraits,
                                      BearingTraits, LineTraits>;
TYPED_TEST_SUITE(LandmarkFactorTest, FactorTraits, TraitsName);

TYPED_TEST(LandmarkFactorTest, ResidualMatchesIndependentModel) {
  constexpr int kDim = TypeParam::kDim;
  std::mt19937 rng(testing::kSeed);
  const std::vector<int> angle_rows = TypeParam::AngleRows();
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = TypeParam::Sample(rng, i);
    const auto cost =
        TypeParam::Create(c.measurement, Eigen::MatrixXd::Identity(kDim, kDim));
    ASSERT_EQ(cost->num_residuals(), kDim);
    const Eigen::VectorXd expected = TypeParam::Expected(c);
    const Eigen::VectorXd r = testing::EvaluateResidual(*cost, this->Params(c));
    for (int row = 0; row < kDim; ++row) {
      const bool is_angle = std::find(angle_rows.begin(), angle_rows.end(),
                                      row) != angle_rows.end();
      if (is_angle) {
        EXPECT_NEAR(AngleDiff(r(row), expected(row)), 0.0, 1e-9)
            << "sample " << i << " row " << row;
        EXPECT_TRUE(testing::InHalfOpenPiRange(r(row))) << r(row);
      } else {
        EXPECT_NEAR(r(row), expected(row), 1e-9)
            << "sample " << i << " row " << row;
      }
    }
  }
}

// The sampler must exercise the wrap: count samples whose raw difference
// "model minus measurement" leaves (-pi, pi] although the true error is small
// (< 0.1 rad); the factor's residual must be that small error.
TYPED_TEST(LandmarkFactorTest, SamplerCrossesTheSeam) {
  const std::vector<int> angle_rows = TypeParam::AngleRows();
  if (angle_rows.empty()) GTEST_SKIP() << "no angle in this measurement";
  std::mt19937 rng(testing::kSeed);
  int crossed = 0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = TypeParam::Sample(rng, i);
    const auto cost = TypeParam::Create(
        c.measurement,
        Eigen::MatrixXd::Identity(TypeParam::kDim, TypeParam::kDim));
    const Eigen::VectorXd r = testing::EvaluateResidual(*cost, this->Params(c));
    const Eigen::VectorXd expected = TypeParam::Expected(c);
    for (int row : angle_rows) {
      const double z = c.measurement(row);
      const double h = Wrap(z + expected(row));  // the noise-free model
      if (std::abs(h - z) > kTestPi && std::abs(expected(row)) < 0.1) {
        ++crossed;
        EXPECT_LT(std::abs(r(row)), 0.1) << "sample " << i;
      }
    }
  }
  EXPECT_GE(crossed, 10);
  this->RecordProperty("samples_crossing_the_seam", crossed);
}

TYPED_TEST(LandmarkFactorTest, WhitenedCostIsMahalanobisWithDenseInformation) {
  constexpr int kDim = TypeParam::kDim;
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = TypeParam::Sample(rng, i);
    Eigen::MatrixXd omega;
    const Eigen::MatrixXd u = DenseSqrtInformation(rng, kDim, &omega);
    const auto cost = TypeParam::Create(c.measurement, u);
    const Eigen::VectorXd e = TypeParam::Expected(c);
    const double mahalanobis = e.dot(omega * e);
    EXPECT_NEAR(testing::EvaluateResidual(*cost, this->Params(c)).squaredNorm(),
                mahalanobis, 1e-9 * (1.0 + mahalanobis))
        << "sample " << i;
  }
}

TYPED_TEST(LandmarkFactorTest, JacobiansMatchNumericDifferentiation) {
  constexpr int kDim = TypeParam::kDim;
  std::mt19937 rng(testing::kSeed);
  const Se2Manifold se2;
  double worst = 0.0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Case c = TypeParam::Sample(rng, i);
    Eigen::MatrixXd omega;
    const auto cost = TypeParam::Create(
        c.measurement, DenseSqrtInformation(rng, kDim, &omega));
    EXPECT_TRUE(testing::JacobiansMatchNumeric(
        *cost, this->Params(c), {&se2, TypeParam::LandmarkManifold()}, &worst))
        << "sample " << i << " pose " << c.T_w_a.transpose() << " landmark "
        << c.landmark.transpose() << " z " << c.measurement.transpose();
  }
  this->RecordProperty("worst_relative_error", ::testing::PrintToString(worst));
}

// ---------------------------------------------------------------- line model

TEST(LineFactor, Case1KnownValue) {
  // Wall x = 5 (alpha = 0, d = 5), robot at (1, 2) facing +y: the wall is
  // 4 m away, to the robot's right (alpha_r = -pi/2).
  const Eigen::Vector2d h = ObserveLine(Eigen::Vector3d(1.0, 2.0, kPi / 2),
                                        Eigen::Vector2d(0.0, 5.0));
  EXPECT_NEAR(h(0), -kPi / 2, 1e-15);
  EXPECT_NEAR(h(1), 4.0, 1e-15);
}

TEST(LineFactor, Case2KnownValue) {
  // Same wall, robot at (7, 0) facing +x: the wall is between origin and
  // robot, 2 m behind it; eq. 5.11 gives alpha_r = 0 - 0 + pi, d_r = 2.
  const Eigen::Vector2d h =
      ObserveLine(Eigen::Vector3d(7.0, 0.0, 0.0), Eigen::Vector2d(0.0, 5.0));
  EXPECT_NEAR(h(0), kPi, 1e-15);
  EXPECT_NEAR(h(1), 2.0, 1e-15);
}

// Independent geometric check: take two points of the world line, move them
// into the robot frame with a 3x3 matrix inverse, and read (alpha_r, d_r >= 0)
// off the robot-frame line through them.
TEST(LineFactor, ObservationMatchesTransformedLinePoints) {
  std::mt19937 rng(testing::kSeed);
  int case_2 = 0;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d a = testing::RandomPose(rng, i);
    const Eigen::Vector2d line(testing::RandomAngle(rng, i + 2),
                               Uniform(rng, 0.3, 10.0));
    const Eigen::Vector2d n(std::cos(line(0)), std::sin(line(0)));
    const Eigen::Vector2d along(-n(1), n(0));
    const Eigen::Vector2d p1 = line(1) * n + Uniform(rng, -5, 5) * along;
    const Eigen::Vector2d p2 = p1 + Uniform(rng, 1, 5) * along;
    const Eigen::Matrix3d a_inv = Homogeneous(a).inverse();
    const Eigen::Vector2d q1 = (a_inv * p1.homogeneous()).head<2>();
    const Eigen::Vector2d q2 = (a_inv * p2.homogeneous()).head<2>();
    const Eigen::Vector2d dir = (q2 - q1).normalized();
    Eigen::Vector2d n_r(dir(1), -dir(0));
    double d_r = n_r.dot(q1);
    if (std::abs(d_r) < 1e-6) continue;  // the robot is on the line
    if (d_r < 0.0) {
      n_r = -n_r;
      d_r = -d_r;
    }
    if (LineIsBetweenOriginAndRobot(a, line)) ++case_2;
    const Eigen::Vector2d h = ObserveLine(a, line);
    EXPECT_NEAR(AngleDiff(h(0), std::atan2(n_r(1), n_r(0))), 0.0, 1e-9) << i;
    EXPECT_NEAR(h(1), d_r, 1e-9) << i;
    EXPECT_TRUE(testing::InHalfOpenPiRange(h(0))) << h(0);
    EXPECT_GE(h(1), 0.0);
  }
  EXPECT_GT(case_2, 50);
}

TEST(LineFactor, LineToWorldInvertsObserveLine) {
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d a = testing::RandomPose(rng, i);
    const Eigen::Vector2d line_a(testing::RandomAngle(rng, i + 1),
                                 Uniform(rng, 0.05, 10.0));
    const Eigen::Vector2d line_w = LineToWorld(a, line_a);
    EXPECT_GE(line_w(1), 0.0);
    EXPECT_TRUE(testing::InHalfOpenPiRange(line_w(0)));
    const Eigen::Vector2d back = ObserveLine(a, line_w);
    EXPECT_NEAR(AngleDiff(back(0), line_a(0)), 0.0, 1e-9) << i;
    EXPECT_NEAR(back(1), line_a(1), 1e-9) << i;
  }
}

TEST(LineFactor, AlphaResidualAcrossTheSeamIsSmall) {
  // Robot-frame alpha is pi - 1e-3, measured as -pi + 1e-3.
  const Eigen::Vector3d a(0.0, 0.0, 0.0);
  const Eigen::Vector2d line_w(kNearPi, 3.0);
  const auto cost = LineFactor::Create(Eigen::Vector2d(-kNearPi, 3.0),
                                       Eigen::Matrix2d::Identity());
  const Eigen::VectorXd r =
      testing::EvaluateResidual(*cost, {a.data(), line_w.data()});
  EXPECT_NEAR(r(0), -2e-3, 1e-12);
  EXPECT_NEAR(r(1), 0.0, 1e-12);
}

// ------------------------------------------------- range-bearing / bearing

TEST(RangeBearingFactor, KnownValueAndInverseModel) {
  // Robot at (1, 1) facing +y; landmark at (0, 1): 1 m away, to the left
  // (bearing +pi/2).
  const Eigen::Vector3d a(1.0, 1.0, kPi / 2);
  const Eigen::Vector2d h = ObserveRangeBearing(a, Eigen::Vector2d(0.0, 1.0));
  EXPECT_NEAR(h(0), 1.0, 1e-15);
  EXPECT_NEAR(h(1), kPi / 2, 1e-15);
  std::mt19937 rng(testing::kSeed);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d pose = testing::RandomPose(rng, i);
    const double range = Uniform(rng, 0.1, 20.0);
    const double bearing = testing::RandomAngle(rng, i + 1);
    const Eigen::Vector2d p = RangeBearingToWorld(pose, range, bearing);
    const Eigen::Vector2d back = ObserveRangeBearing(pose, p);
    EXPECT_NEAR(back(0), range, 1e-9) << i;
    EXPECT_NEAR(AngleDiff(back(1), bearing), 0.0, 1e-9) << i;
  }
}

TEST(RangeBearingFactor, BearingResidualAcrossTheSeamIsSmall) {
  // Landmark right behind the robot, slightly to its left (bearing pi - 1e-3)
  // measured slightly to its right (-pi + 1e-3).
  const Eigen::Vector3d a(0.0, 0.0, 0.0);
  const Eigen::Vector2d p = RangeBearingToWorld(a, 2.0, kNearPi);
  const auto cost =
      RangeBearingFactor::Create(2.0, -kNearPi, Eigen::Matrix2d::Identity());
  const Eigen::VectorXd r =
      testing::EvaluateResidual(*cost, {a.data(), p.data()});
  EXPECT_NEAR(r(0), 0.0, 1e-12);
  EXPECT_NEAR(r(1), -2e-3, 1e-12);
}

// The analytic cost function against the autodiff functor it replaces, with
// a dense (non-diagonal) square-root information, behind the robot (across
// the bearing seam) and close to the sensor.
TEST(RangeBearingFactor, AnalyticJacobiansMatchAutoDiff) {
  std::mt19937 rng(testing::kSeed + 7);
  int evaluated = 0;
  for (int i = 0; i < kNumProbes; ++i) {
    const Eigen::Vector3d a = testing::RandomPose(rng, i);
    const double range =
        i % 10 == 0 ? Uniform(rng, 1e-3, 1e-2) : Uniform(rng, 0.2, 30.0);
    const Eigen::Vector2d p =
        RangeBearingToWorld(a, range, testing::RandomAngle(rng, i + 1));
    Eigen::Matrix2d u;
    u << Uniform(rng, 0.5, 20.0), Uniform(rng, -2.0, 2.0), 0.0,
        Uniform(rng, 1.0, 50.0);
    const double z_range = range + Gaussian(rng, 0.1);
    const double z_bearing = Wrap(testing::RandomAngle(rng, i + 2));
    const auto analytic = RangeBearingFactor::Create(z_range, z_bearing, u);
    const auto autodiff =
        RangeBearingFactor::CreateAutoDiff(z_range, z_bearing, u);
    const double* params[] = {a.data(), p.data()};
    Eigen::Vector2d r_a, r_d;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> ja_pose, jd_pose;
    Eigen::Matrix<double, 2, 2, Eigen::RowMajor> ja_lm, jd_lm;
    double* ja[] = {ja_pose.data(), ja_lm.data()};
    double* jd[] = {jd_pose.data(), jd_lm.data()};
    ASSERT_TRUE(analytic->Evaluate(params, r_a.data(), ja)) << i;
    ASSERT_TRUE(autodiff->Evaluate(params, r_d.data(), jd)) << i;
    const double scale = 1.0 + jd_pose.norm() + jd_lm.norm();
    EXPECT_NEAR((r_a - r_d).norm(), 0.0, 1e-12 * (1.0 + r_d.norm())) << i;
    EXPECT_NEAR((ja_pose - jd_pose).norm(), 0.0, 1e-12 * scale) << i;
    EXPECT_NEAR((ja_lm - jd_lm).norm(), 0.0, 1e-12 * scale) << i;
    // Only some Jacobians requested (Ceres asks for the free blocks only).
    double* only_lm[] = {nullptr, ja_lm.data()};
    ja_lm.setZero();
    ASSERT_TRUE(analytic->Evaluate(params, r_a.data(), only_lm)) << i;
    EXPECT_NEAR((ja_lm - jd_lm).norm(), 0.0, 1e-12 * scale) << i;
    ++evaluated;
  }
  EXPECT_EQ(evaluated, kNumProbes);
}

TEST(RangeBearingFactor, LandmarkAtTheSensorFailsToEvaluate) {
  const Eigen::Vector3d a(1.0, 2.0, 0.3);
  const Eigen::Vector2d p(1.0, 2.0);
  const auto cost =
      RangeBearingFactor::Create(1.0, 0.0, Eigen::Matrix2d::Identity());
  const double* params[] = {a.data(), p.data()};
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> j_pose;
  Eigen::Matrix<double, 2, 2, Eigen::RowMajor> j_lm;
  double* j[] = {j_pose.data(), j_lm.data()};
  EXPECT_FALSE(cost->Evaluate(params, r.data(), j));
  EXPECT_FALSE(cost->Evaluate(params, r.data(), nullptr));
}

TEST(BearingFactor, ResidualAcrossTheSeamIsSmallAndScaled) {
  const Eigen::Vector3d a(1.0, 2.0, kPi / 2);
  // Landmark 1 m behind the robot, 1 mm to its right: bearing pi - 1e-3.
  const Eigen::Vector2d p(1.0 - 1e-3, 1.0);
  const double h = ObserveBearing(a, p);
  EXPECT_TRUE(testing::InHalfOpenPiRange(h)) << h;
  const auto cost = BearingFactor::Create(Wrap(h + 2e-3), 10.0);
  const Eigen::VectorXd r =
      testing::EvaluateResidual(*cost, {a.data(), p.data()});
  EXPECT_NEAR(r(0), -2e-2, 1e-10);  // 10 [1/rad] * (-2e-3 rad)
}

}  // namespace
}  // namespace splam
