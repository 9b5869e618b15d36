// TargetEif (eq. 3.12-3.13): equals batch least squares on a static toy case,
// NEES within chi-square bounds, bad input leaves the estimate alone.
#include "solvers/eif.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <random>

#include "factors/bearing_factor.h"
#include "factors/chi_square.h"
#include "factors/gaussian_prior_factor.h"
#include "factors/noise.h"
#include "factors/uav_camera.h"

namespace splam {
namespace {

std::vector<Eigen::Vector3d> SensorPoses(int count, double radius) {
  std::vector<Eigen::Vector3d> poses;
  for (int i = 0; i < count; ++i) {
    const double a = 2.0 * kPi * i / count + 0.3;
    // Facing the origin, slightly off so bearings are not all zero.
    poses.emplace_back(radius * std::cos(a), radius * std::sin(a),
                       WrapAngle(a + kPi + 0.1 * std::sin(3.0 * i)));
  }
  return poses;
}

// Batch MAP over one target: the prior and every bearing in one Ceres
// problem (sensor poses constant). Returns the optimum and J^T J there.
void BatchSolve(const Eigen::Vector2d& prior_mean,
                const Eigen::Matrix2d& prior_information,
                const std::vector<BearingObservation>& observations,
                Eigen::Vector2d* mean, Eigen::Matrix2d* information) {
  ceres::Problem problem;
  *mean = prior_mean;
  std::vector<Eigen::Vector3d> poses;
  poses.reserve(observations.size());
  for (const BearingObservation& o : observations) {
    poses.push_back(o.sensor_pose);
    problem.AddResidualBlock(
        BearingFactor::Create(o.bearing_rad, 1.0 / o.sigma_rad).release(),
        nullptr, poses.back().data(), mean->data());
    problem.SetParameterBlockConstant(poses.back().data());
  }
  Eigen::Matrix2d U;
  ASSERT_TRUE(SqrtInformationFromInformation<2>(prior_information, &U).ok());
  Status status;
  auto prior =
      GaussianPriorFactor::Create({PriorBlock{2, -1}}, prior_mean, U, &status);
  ASSERT_TRUE(status.ok()) << status.message();
  problem.AddResidualBlock(prior.release(), nullptr, mean->data());
  ceres::Solver::Options options;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable());
  ceres::Problem::EvaluateOptions eval;
  eval.parameter_blocks = {mean->data()};
  ceres::CRSMatrix J;
  problem.Evaluate(eval, nullptr, nullptr, nullptr, &J);
  Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(J.num_rows, J.num_cols);
  for (int r = 0; r < J.num_rows; ++r) {
    for (int k = J.rows[r]; k < J.rows[r + 1]; ++k) {
      dense(r, J.cols[k]) = J.values[k];
    }
  }
  *information = dense.transpose() * dense;
}

TEST(EifTest, EqualsBatchLeastSquaresOnNoiseFreeBearings) {
  // Prior mean at the truth and exact bearings: every innovation is zero, so
  // the EIF never moves and its information must equal the batch J^T J.
  const Eigen::Vector2d truth(1.0, -2.0);
  Eigen::Matrix2d prior;
  prior << 0.2, 0.05, 0.05, 0.1;
  TargetEif eif;
  int id;
  ASSERT_TRUE(eif.AddTarget(truth, prior, &id).ok());
  std::vector<BearingObservation> all;
  const auto poses = SensorPoses(7, 12.0);
  for (size_t i = 0; i < poses.size(); ++i) {
    BearingObservation o;
    o.target = id;
    o.sensor_pose = poses[i];
    o.bearing_rad = ObserveBearing<double>(poses[i], truth);
    o.sigma_rad = 0.03 * (1 + 0.2 * i);
    all.push_back(o);
    // Two robots' bearings fused at once every other step.
    if (i % 2 == 1 || i + 1 == poses.size()) {
      std::vector<BearingObservation> step(all.end() - (i % 2 == 1 ? 2 : 1),
                                           all.end());
      ASSERT_TRUE(eif.Update(step).ok());
    }
  }
  Eigen::Vector2d batch_mean;
  Eigen::Matrix2d batch_information;
  BatchSolve(truth, prior, all, &batch_mean, &batch_information);
  EXPECT_LT((eif.mean(id) - truth).norm(), 1e-12);
  EXPECT_LT((batch_mean - truth).norm(), 1e-8);
  EXPECT_LT((eif.information(id) - batch_information).norm(),
            1e-9 * batch_information.norm());
}

TEST(EifTest, CloseToBatchOnNoisyBearings) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Vector2d truth(0.5, 0.5);
  const Eigen::Matrix2d prior = Eigen::Matrix2d::Identity() / 4.0;  // 2 m
  const Eigen::Vector2d prior_mean = truth + Eigen::Vector2d(1.0, -0.8);
  TargetEif eif;
  int id;
  ASSERT_TRUE(eif.AddTarget(prior_mean, prior, &id).ok());
  std::vector<BearingObservation> all;
  for (const Eigen::Vector3d& pose : SensorPoses(12, 15.0)) {
    BearingObservation o{id, pose, 0.0, 0.03};
    o.bearing_rad =
        WrapAngle(ObserveBearing<double>(pose, truth) + 0.03 * n01(rng));
    all.push_back(o);
    ASSERT_TRUE(eif.Update({o}).ok());
  }
  Eigen::Vector2d batch_mean;
  Eigen::Matrix2d batch_information;
  BatchSolve(prior_mean, prior, all, &batch_mean, &batch_information);
  // One linearisation per bearing (filter) vs the batch optimum: the gap is
  // second order, far below the posterior standard deviation.
  const Eigen::Vector2d gap = eif.mean(id) - batch_mean;
  EXPECT_LT(std::sqrt(gap.dot(batch_information * gap)), 0.2);
  EXPECT_LT((eif.information(id) - batch_information).norm(),
            0.05 * batch_information.norm());
}

EifOptions Statistical() {
  EifOptions options;
  options.linearisation = EifLinearisation::kStatistical;
  return options;
}

// Where the bearing is nearly linear over the prior (2 cm at 15 m) the
// statistically linearised update is the standard one: the same mean to
// 1e-3 posterior sigma, the same information to 1e-3.
TEST(EifTest,
     StatisticalLinearisationIsTheStandardUpdateWhereTheModelIsLinear) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Vector2d truth(0.5, 0.5);
  const Eigen::Matrix2d prior = Eigen::Matrix2d::Identity() / 4e-4;  // 2 cm
  const Eigen::Vector2d prior_mean = truth + Eigen::Vector2d(0.02, -0.01);
  TargetEif statistical(Statistical()), standard;
  int id;
  ASSERT_TRUE(statistical.AddTarget(prior_mean, prior, &id).ok());
  ASSERT_TRUE(standard.AddTarget(prior_mean, prior, &id).ok());
  for (const Eigen::Vector3d& pose : SensorPoses(12, 15.0)) {
    BearingObservation o{id, pose, 0.0, 0.001};
    o.bearing_rad =
        WrapAngle(ObserveBearing<double>(pose, truth) + 0.001 * n01(rng));
    ASSERT_TRUE(statistical.Update({o}).ok());
    ASSERT_TRUE(standard.Update({o}).ok());
  }
  const Eigen::Vector2d gap = statistical.mean(id) - standard.mean(id);
  EXPECT_LT(std::sqrt(gap.dot(standard.information(id) * gap)), 1e-3);
  EXPECT_LT((statistical.information(id) - standard.information(id)).norm(),
            1e-3 * standard.information(id).norm());
  EXPECT_GT((statistical.information(id) - prior).norm(),
            0.5 * prior.norm());  // the bearings did inform it
}

// Monte Carlo: 400 targets drawn from the prior, observed by two robots on
// opposite arcs for 6 steps; the filter's ANEES must lie within the
// two-sided 95 % chi-square bounds of 2 x 400 dof.
void ExpectNeesWithinChiSquareBounds(const EifOptions& options) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  const int runs = 400;
  const double sigma_prior = 2.0, sigma = 0.03;
  double nees_sum = 0.0;
  for (int run = 0; run < runs; ++run) {
    const Eigen::Vector2d mean0(0.0, 0.0);
    const Eigen::Vector2d truth =
        mean0 + sigma_prior * Eigen::Vector2d(n01(rng), n01(rng));
    TargetEif eif(options);
    int id;
    ASSERT_TRUE(
        eif.AddTarget(mean0,
                      Eigen::Matrix2d::Identity() / (sigma_prior * sigma_prior),
                      &id)
            .ok());
    for (int step = 0; step < 6; ++step) {
      std::vector<BearingObservation> obs;
      for (int robot = 0; robot < 2; ++robot) {
        const double a = (robot == 0 ? 0.2 : 2.4) + 0.15 * step;
        const Eigen::Vector3d pose(15 * std::cos(a), 15 * std::sin(a), a + kPi);
        obs.push_back(
            {id, pose,
             WrapAngle(ObserveBearing<double>(pose, truth) + sigma * n01(rng)),
             sigma});
      }
      ASSERT_TRUE(eif.Update(obs).ok());
    }
    const Eigen::Vector2d e = eif.mean(id) - truth;
    nees_sum += e.dot(eif.information(id) * e);
  }
  const double low = ChiSquareQuantile(0.025, 2.0 * runs) / runs;
  const double high = ChiSquareQuantile(0.975, 2.0 * runs) / runs;
  const double anees = nees_sum / runs;
  EXPECT_GT(anees, low);
  EXPECT_LT(anees, high) << "ANEES " << anees << " bounds [" << low << ", "
                         << high << "]";
}

// The statistically linearised 2D filter on the same Monte-Carlo case.
TEST(EifTest, StatisticalLinearisationNeesWithinChiSquareBounds) {
  ExpectNeesWithinChiSquareBounds(Statistical());
}

TEST(EifTest, InvalidOptionsAreRejected) {
  std::string error;
  EXPECT_TRUE(EifOptions().IsValid(&error));
  EXPECT_TRUE(Statistical().IsValid(&error));
  EifOptions bad;
  bad.linearisation = static_cast<EifLinearisation>(7);
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("linearisation"), std::string::npos) << error;
}

TEST(EifTest, NeesWithinChiSquareBounds) {
  ExpectNeesWithinChiSquareBounds(EifOptions());
}

TEST(EifTest, BadInputIsAnErrorAndChangesNothing) {
  TargetEif eif;
  int id;
  Eigen::Matrix2d bad;
  bad << 1, 0, 0, -1;
  EXPECT_FALSE(eif.AddTarget(Eigen::Vector2d(0, 0), bad, &id).ok());
  EXPECT_FALSE(eif.AddTarget(Eigen::Vector2d(std::nan(""), 0),
                             Eigen::Matrix2d::Identity(), &id)
                   .ok());
  ASSERT_TRUE(
      eif.AddTarget(Eigen::Vector2d(0, 0), Eigen::Matrix2d::Identity(), &id)
          .ok());
  const BearingObservation good{id, Eigen::Vector3d(10, 0, kPi), 0.1, 0.03};
  for (BearingObservation o :
       {BearingObservation{7, good.sensor_pose, 0.1, 0.03},
        BearingObservation{id, good.sensor_pose, std::nan(""), 0.03},
        BearingObservation{id, good.sensor_pose, 0.1, 0.0},
        BearingObservation{id, Eigen::Vector3d(0, 0, 0), 0.1, 0.03}}) {
    const Status s = eif.Update({good, o});
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("observation 1"), std::string::npos)
        << s.message();
    EXPECT_EQ(eif.mean(id), Eigen::Vector2d(0, 0));
    EXPECT_EQ(eif.information(id), Eigen::Matrix2d::Identity());
  }
}

// A miss by a sensor that would have seen everything right of the mean: the
// belief becomes the half-Gaussian's moments. For N(mu, s^2) truncated to
// x < mu: mean mu - s sqrt(2/pi), variance s^2 (1 - 2/pi); the other
// coordinate (independent) keeps its moments. Tolerances: 4 Monte Carlo
// standard errors of the ~1000 samples kept.
TEST(EifTest, MissTruncatesTheBeliefToWhereTheSensorWouldNotHaveSeen) {
  TargetEif eif;
  int id;
  Eigen::Matrix2d information = Eigen::Vector2d(1.0 / 4.0, 1.0).asDiagonal();
  ASSERT_TRUE(eif.AddTarget(Eigen::Vector2d(1, 2), information, &id).ok());
  ASSERT_TRUE(
      eif.ApplyMiss(id, [](const Eigen::Vector2d& x) { return x(0) > 1.0; })
          .ok());
  const double kept = 1000.0;
  const double var0 = 4.0 * (1.0 - 2.0 / kPi);
  const Eigen::Matrix2d cov = eif.Covariance(id);
  EXPECT_NEAR(eif.mean(id)(0), 1.0 - 2.0 * std::sqrt(2.0 / kPi),
              4.0 * std::sqrt(var0 / kept));
  EXPECT_NEAR(eif.mean(id)(1), 2.0, 4.0 * std::sqrt(1.0 / kept));
  // Sample variances: standard error about var * sqrt(2 / n) (a little more
  // for the half-normal's heavier relative tails; 5 of them).
  EXPECT_NEAR(cov(0, 0), var0, 5.0 * var0 * std::sqrt(2.0 / kept));
  EXPECT_NEAR(cov(1, 1), 1.0, 5.0 * std::sqrt(2.0 / kept));
  EXPECT_NEAR(cov(0, 1), 0.0, 4.0 * std::sqrt(var0 / kept));
  // The mean moved away from the region seen, and the belief narrowed.
  EXPECT_LT(eif.mean(id)(0), 0.0);
  EXPECT_LT(cov(0, 0), 0.5 * 4.0);
}

// Misses truncate the base belief (the prior with the detections fused in)
// once each: the same footprint missed again changes nothing (re-truncating
// the moment-matched Gaussian would move it again), two footprints truncate
// to outside both (x < 1 and y < 2.5: each independent coordinate gets its
// truncated-normal mean, mu - s phi(a) / Phi(a) with a = 0 and 0.5, within 4
// standard errors of the ~690 samples kept), and the misses outlive a
// detection, so the same miss after it changes nothing either.
TEST(EifTest, MissesTruncateOnceAcrossDetections) {
  TargetEif eif;
  int id;
  Eigen::Matrix2d information = Eigen::Vector2d(1.0 / 4.0, 1.0).asDiagonal();
  ASSERT_TRUE(eif.AddTarget(Eigen::Vector2d(1, 2), information, &id).ok());
  auto right = [](const Eigen::Vector2d& x) { return x(0) > 1.0; };
  auto above = [](const Eigen::Vector2d& x) { return x(1) > 2.5; };
  ASSERT_TRUE(eif.ApplyMiss(id, right).ok());
  const Eigen::Vector2d once_mean = eif.mean(id);
  const Eigen::Matrix2d once_information = eif.information(id);
  ASSERT_TRUE(eif.ApplyMiss(id, right).ok());
  EXPECT_EQ(eif.mean(id), once_mean);
  EXPECT_EQ(eif.information(id), once_information);
  ASSERT_TRUE(eif.ApplyMiss(id, above).ok());
  const double kept = 690.0;
  const double phi = std::exp(-0.125) / std::sqrt(2.0 * kPi);  // phi(0.5)
  const double Phi = 0.5 * std::erfc(-0.5 / std::sqrt(2.0));   // Phi(0.5)
  const double var1 = 1.0 - 0.5 * phi / Phi - (phi / Phi) * (phi / Phi);
  EXPECT_NEAR(eif.mean(id)(0), 1.0 - 2.0 * std::sqrt(2.0 / kPi),
              4.0 * std::sqrt(4.0 * (1.0 - 2.0 / kPi) / kept));
  EXPECT_NEAR(eif.mean(id)(1), 2.0 - phi / Phi, 4.0 * std::sqrt(var1 / kept));
  // A bearing from far to the left along the x axis: informative in y only.
  BearingObservation o;
  o.target = id;
  o.sensor_pose = Eigen::Vector3d(-100.0, eif.mean(id)(1), 0.0);
  o.bearing_rad = 0.0;
  o.sigma_rad = 0.01;
  ASSERT_TRUE(eif.Update({o}).ok());
  const Eigen::Vector2d detected_mean = eif.mean(id);
  const Eigen::Matrix2d detected_information = eif.information(id);
  // x keeps its truncated moments (the bearing says nothing about x).
  EXPECT_NEAR(detected_mean(0), 1.0 - 2.0 * std::sqrt(2.0 / kPi),
              4.0 * std::sqrt(4.0 * (1.0 - 2.0 / kPi) / kept));
  ASSERT_TRUE(eif.ApplyMiss(id, right).ok());
  EXPECT_EQ(eif.mean(id), detected_mean);
  EXPECT_EQ(eif.information(id), detected_information);
}

// A miss, then a detection of the part the miss excluded: the posterior is
// the prior times the detection's likelihood, truncated. Prior x ~ N(0, 1),
// miss of x > 0, then a bearing from (0, -100) whose x is 0.5 with sigma
// 0.5 m: prior times likelihood N(0.4, 0.2), truncated to x < 0, has mean
// 0.4 - s lambda(a) and sd s sqrt(1 - a lambda - lambda^2), a = -0.4 / s,
// lambda = phi(a) / Phi(a) (-0.245, 0.205). Updating the moment-matched
// half-normal instead gives mean -0.03, sd 0.39 (the detection pulls the
// belief over the edge the miss set).
// A N(0, I) target (id 0) after a miss of the half-plane sign * x > 0.
TargetEif HalfNormalAfterAMiss(double sign) {
  TargetEif eif;
  int id;
  EXPECT_TRUE(
      eif.AddTarget(Eigen::Vector2d(0, 0), Eigen::Matrix2d::Identity(), &id)
          .ok());
  EXPECT_TRUE(
      eif.ApplyMiss(
             id, [sign](const Eigen::Vector2d& x) { return sign * x(0) > 0.0; })
          .ok());
  return eif;
}

TEST(EifTest, DetectionAfterAMissKeepsTheTruncation) {
  TargetEif eif = HalfNormalAfterAMiss(1.0);
  const int id = 0;
  BearingObservation o;
  o.target = id;
  o.sensor_pose = Eigen::Vector3d(0.0, -100.0, 0.0);
  o.bearing_rad = std::atan2(100.0, 0.5);
  o.sigma_rad = 0.005;
  ASSERT_TRUE(eif.Update({o}).ok());
  const double s = std::sqrt(0.2);
  const double a = -0.4 / s;
  const double phi = std::exp(-0.5 * a * a) / std::sqrt(2.0 * kPi);
  const double Phi = 0.5 * std::erfc(-a / std::sqrt(2.0));
  const double lambda = phi / Phi;
  const double sd = s * std::sqrt(1.0 - a * lambda - lambda * lambda);
  EXPECT_NEAR(eif.mean(id)(0), 0.4 - s * lambda, 0.2 * sd);
  EXPECT_NEAR(std::sqrt(eif.Covariance(id)(0, 0)), sd, 0.2 * sd);
  EXPECT_NEAR(eif.mean(id)(1), 0.0, 0.2);
}

// A sensor sweeping the belief from the right, further left at each step:
// with nothing detected the belief stays the prior truncated to x < edge,
// whose mean -phi(e) / Phi(e) and standard deviation are checked to 0.2 of
// that standard deviation at every step, down to 2.5 prior sigmas (0.6 % of
// the prior left). Re-truncating the moment-matched Gaussian instead counts
// each strip again: at e = -2 it gave a mean 0.8 sigma too close and a
// standard deviation 5x too small.
TEST(EifTest, SweepingMissesKeepTheExactTruncation) {
  TargetEif eif;
  int id;
  ASSERT_TRUE(
      eif.AddTarget(Eigen::Vector2d(0, 0), Eigen::Matrix2d::Identity(), &id)
          .ok());
  for (double e : {1.0, 0.0, -1.0, -1.5, -2.0, -2.5}) {
    const Status s =
        eif.ApplyMiss(id, [e](const Eigen::Vector2d& x) { return x(0) > e; });
    ASSERT_TRUE(s.ok()) << "edge " << e << ": " << s.message();
    const double phi = std::exp(-0.5 * e * e) / std::sqrt(2.0 * kPi);
    const double Phi = 0.5 * std::erfc(-e / std::sqrt(2.0));
    const double lambda = phi / Phi;
    const double sd = std::sqrt(1.0 - e * lambda - lambda * lambda);
    EXPECT_NEAR(eif.mean(id)(0), -lambda, 0.2 * sd) << "edge " << e;
    EXPECT_NEAR(std::sqrt(eif.Covariance(id)(0, 0)), sd, 0.2 * sd)
        << "edge " << e;
    EXPECT_NEAR(eif.mean(id)(1), 0.0, 0.2) << "edge " << e;
  }
}

// Monte Carlo with misses: a target drawn from the prior (3 m x 1.5 m), a
// sensor whose 2 m disc is pointed each step near the estimate (as a
// planner does, so what is detected depends on where the target is); a
// target inside the disc gives a bearing from 50 m away (0.01 rad), one
// outside a miss of the disc (ignored when use_misses is false). Returns
// the ANEES over 400 runs of 12 steps.
struct MissRunCounts {
  int misses = 0, detections = 0, rejected = 0;
};
double AneesWithMisses2d(bool use_misses, MissRunCounts* counts) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  const int runs = 400, steps = 12;
  const double radius = 2.0, sigma = 0.01;
  const Eigen::Vector2d sd_prior(3.0, 1.5);
  double nees_sum = 0.0;
  for (int run = 0; run < runs; ++run) {
    const Eigen::Vector2d truth(sd_prior(0) * n01(rng), sd_prior(1) * n01(rng));
    TargetEif eif(Statistical());
    int id;
    const Eigen::Matrix2d prior =
        sd_prior.cwiseInverse().cwiseAbs2().asDiagonal();
    EXPECT_TRUE(eif.AddTarget(Eigen::Vector2d::Zero(), prior, &id).ok());
    for (int step = 0; step < steps; ++step) {
      const Eigen::Vector2d centre =
          eif.mean(id) + 1.5 * Eigen::Vector2d(n01(rng), n01(rng));
      if ((truth - centre).norm() < radius) {
        const double a = angle(rng);
        const Eigen::Vector3d pose(centre(0) + 50.0 * std::cos(a),
                                   centre(1) + 50.0 * std::sin(a), a + kPi);
        BearingObservation o{
            id, pose,
            WrapAngle(ObserveBearing<double>(pose, truth) + sigma * n01(rng)),
            sigma};
        EXPECT_TRUE(eif.Update({o}).ok());
        ++counts->detections;
      } else if (use_misses) {
        const Status s =
            eif.ApplyMiss(id, [centre, radius](const Eigen::Vector2d& x) {
              return (x - centre).norm() < radius;
            });
        s.ok() ? ++counts->misses : ++counts->rejected;
      }
    }
    const Eigen::Vector2d e = eif.mean(id) - truth;
    nees_sum += e.dot(eif.information(id) * e);
  }
  return nees_sum / runs;
}

// With the misses the ANEES lies within the two-sided 95 % chi-square
// bounds of 800 dof; with the detections alone the same runs are
// over-confident (the selection effect of pointing the sensor at the
// estimate: measured 2.49 against the upper bound 2.20; 1.89 with them,
// bounds 1.81-2.20).
TEST(EifTest, NeesWithMissesWithinChiSquareBoundsAndOverconfidentWithout) {
  const double low = ChiSquareQuantile(0.025, 800.0) / 400.0;
  const double high = ChiSquareQuantile(0.975, 800.0) / 400.0;
  MissRunCounts with, without;
  const double anees = AneesWithMisses2d(true, &with);
  EXPECT_GT(anees, low) << "ANEES " << anees;
  EXPECT_LT(anees, high) << "ANEES " << anees << " bounds [" << low << ", "
                         << high << "]";
  // Both kinds of news happened often, and the misses were almost never
  // rejected as contradicting the belief.
  EXPECT_GT(with.misses, 400 * 12 / 4) << with.misses;
  EXPECT_GT(with.detections, 400 * 12 / 8) << with.detections;
  EXPECT_LE(with.rejected, 10) << with.rejected;
  const double detections_only = AneesWithMisses2d(false, &without);
  RecordProperty("anees_with_misses", std::to_string(anees));
  RecordProperty("anees_detections_only", std::to_string(detections_only));
  EXPECT_GT(detections_only, high)
      << "detections only: ANEES " << detections_only;
}

// Two misses whose second takes the core of the first's truncated belief:
// prior N(0, I), miss of x < 0, then of the disc of radius R around the
// half-normal's mean (sqrt(2 / pi), 0). What is left (44 % and 19 % of the
// half-plane's mass) lies mostly where the moment-matched half-normal (the
// proposal) is thin. Checked against quadrature of the prior
// over what is left (a 0.01 grid over [-8, 8]^2), to 0.15 of the exact
// standard deviation (mean) and 15 % (standard deviations).
TEST(EifTest, MissOfTheTruncatedCoreKeepsTheExactMoments) {
  for (double R : {1.0, 1.5}) {
    TargetEif eif = HalfNormalAfterAMiss(-1.0);
    const int id = 0;
    const Eigen::Vector2d core(std::sqrt(2.0 / kPi), 0.0);  // half-normal
    auto disc = [core, R](const Eigen::Vector2d& x) {
      return (x - core).norm() < R;
    };
    const Status s = eif.ApplyMiss(id, disc);
    ASSERT_TRUE(s.ok()) << "R " << R << ": " << s.message();
    double w = 0.0;
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
    for (double x = -8.0; x <= 8.0; x += 0.01) {
      for (double y = -8.0; y <= 8.0; y += 0.01) {
        const Eigen::Vector2d p(x, y);
        if (x < 0.0 || disc(p)) continue;
        const double d = std::exp(-0.5 * p.squaredNorm());
        w += d;
        m += d * p;
        second += d * p * p.transpose();
      }
    }
    m /= w;
    const Eigen::Matrix2d cov = second / w - m * m.transpose();
    const Eigen::Matrix2d estimate = eif.Covariance(id);
    for (int k = 0; k < 2; ++k) {
      const double sd = std::sqrt(cov(k, k));
      EXPECT_NEAR(eif.mean(id)(k), m(k), 0.15 * sd) << "R " << R << " k " << k;
      EXPECT_NEAR(std::sqrt(estimate(k, k)), sd, 0.15 * sd)
          << "R " << R << " k " << k;
    }
  }
}

TEST(EifTest, MissWhereTheBeliefIsNotChangesNothing) {
  TargetEif eif;
  int id;
  ASSERT_TRUE(
      eif.AddTarget(Eigen::Vector2d(1, 2), Eigen::Matrix2d::Identity(), &id)
          .ok());
  const Status s =
      eif.ApplyMiss(id, [](const Eigen::Vector2d& x) { return x(0) > 100.0; });
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(eif.mean(id), Eigen::Vector2d(1, 2));
  EXPECT_EQ(eif.information(id), Eigen::Matrix2d::Identity());
}

TEST(EifTest, MissThatContradictsTheBeliefIsAnErrorAndChangesNothing) {
  TargetEif eif;
  int id;
  ASSERT_TRUE(
      eif.AddTarget(Eigen::Vector2d(1, 2), Eigen::Matrix2d::Identity(), &id)
          .ok());
  Status s = eif.ApplyMiss(id, [](const Eigen::Vector2d&) { return true; });
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("not detected"), std::string::npos) << s.message();
  s = eif.ApplyMiss(id + 1, [](const Eigen::Vector2d&) { return false; });
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unknown target id"), std::string::npos)
      << s.message();
  EXPECT_EQ(eif.mean(id), Eigen::Vector2d(1, 2));
  EXPECT_EQ(eif.information(id), Eigen::Matrix2d::Identity());
  EifOptions bad;
  std::string error;
  for (int n : {99, 1001, 0}) {
    bad.miss_samples = n;
    EXPECT_FALSE(bad.IsValid(&error)) << n;
    EXPECT_NE(error.find("miss_samples"), std::string::npos) << error;
  }
}

// The UAV camera (eq. 3.35): the filter's Jacobian is minus the derivative
// of its innovation, checked by central differences.
TEST(UavEifTest, CameraJacobianMatchesNumericDifferences) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 100; ++i) {
    CameraObservation o;
    o.target = 0;
    o.sensor_state << 200 * u(rng), 200 * u(rng), 200 + 50 * u(rng),
        0.5 * u(rng), 0.1 * u(rng), kPi * u(rng);
    o.z << kPi * u(rng), -0.5 * kPi + 0.5 * u(rng);
    o.sigma_rad = kPi / 36;
    const Eigen::Vector3d target(100 * u(rng), 100 * u(rng), 10 * u(rng));
    Eigen::Matrix<double, 2, 3> H, unused;
    Eigen::Vector2d innovation, plus, minus;
    CameraJacobianAndInnovation(o, target, &H, &innovation);
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d tp = target, tm = target;
      tp(c) += 1e-4;
      tm(c) -= 1e-4;
      CameraJacobianAndInnovation(o, tp, &unused, &plus);
      CameraJacobianAndInnovation(o, tm, &unused, &minus);
      for (int r = 0; r < 2; ++r) {
        const double numeric = -WrapAngle(plus(r) - minus(r)) / 2e-4;
        EXPECT_NEAR(H(r, c), numeric, 1e-6 * (1 + std::abs(numeric)))
            << i << " " << r << c;
      }
    }
  }
}

// Where the UAVs are when they observe the target (at the origin).
enum class UavGeometry {
  // Banked right (+pi/6) on clockwise circles whose camera footprint (on the
  // outside of the turn) sweeps over the target: nadir 60-170 m away.
  kBankedCircles,
  // Level flight (footprint centred below the UAV) anywhere within 50 m of
  // the target: the azimuth is measured from a nadir 0-50 m away, as when
  // the planner flies straight over a target.
  kLevelOverhead,
};

// ANEES of the 3D filter on camera measurements from 2 UAVs at 200 m and
// 250 m, 30 steps, only in-view measurements used, prior sd (1 sigma, x y z)
// around the target.
double UavAnees(const Eigen::Vector3d& sd, int runs, uint64_t seed, int* seen,
                UavGeometry geometry = UavGeometry::kBankedCircles,
                const EifOptions& options = {}) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double sigma = kPi / 36;
  double nees_sum = 0.0;
  *seen = 0;
  for (int run = 0; run < runs; ++run) {
    const Eigen::Vector3d truth(0, 0, 0);
    const Eigen::Vector3d mean0 =
        truth + sd.cwiseProduct(Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
    UavTargetEif eif(options);
    int id;
    EXPECT_TRUE(
        eif.AddTarget(
               mean0,
               sd.cwiseProduct(sd).cwiseInverse().asDiagonal().toDenseMatrix(),
               &id)
            .ok());
    for (int step = 0; step < 30; ++step) {
      std::vector<CameraObservation> obs;
      for (int uav = 0; uav < 2; ++uav) {
        const double h = 200.0 + 50.0 * uav;
        CameraObservation o;
        o.target = id;
        if (geometry == UavGeometry::kBankedCircles) {
          const double bank = kPi / 6;
          const double radius = 30.0 * 30.0 / (kGravityMps2 * std::tan(bank));
          const double ring = radius + h * std::tan(bank);
          const double a = (uav == 0 ? 0.0 : 2.0) - 0.12 * step;
          // Centre of the turn at distance `ring` from the target.
          const Eigen::Vector2d centre(ring * std::cos(a + 1.0),
                                       ring * std::sin(a + 1.0));
          const double b = a + 1.0 + kPi + 0.15 * std::sin(1.3 * step);
          const Eigen::Vector2d p =
              centre + radius * Eigen::Vector2d(std::cos(b), std::sin(b));
          o.sensor_state << p.x(), p.y(), h, bank, 0.0, b - kPi / 2;
        } else {
          const double r = 50.0 * std::sqrt(unit(rng)), a = 2 * kPi * unit(rng);
          o.sensor_state << r * std::cos(a), r * std::sin(a), h, 0.0, 0.0,
              kPi * (2 * unit(rng) - 1);
        }
        if (!UavCameraSees(o.sensor_state, truth, kPi / 12)) continue;
        const Eigen::Vector2d z =
            ObserveUavCamera<double>(o.sensor_state, truth);
        o.z << WrapAngle(z(0) + sigma * n01(rng)), z(1) + sigma * n01(rng);
        o.sigma_rad = sigma;
        obs.push_back(o);
        ++*seen;
      }
      EXPECT_TRUE(eif.Update(obs).ok());
    }
    const Eigen::Vector3d e = eif.mean(id) - truth;
    nees_sum += e.dot(eif.information(id) * e);
  }
  return nees_sum / runs;
}

// With a prior tight enough for the linearisation (5 m x 5 m x 5 m at
// 100-300 m range) the filter is consistent: ANEES within the two-sided 95 %
// chi2(3 runs) / runs bounds.
TEST(UavEifTest, NeesWithinChiSquareBounds) {
  const int runs = 300;
  int seen = 0;
  const double anees = UavAnees(Eigen::Vector3d(5, 5, 5), runs, 23, &seen);
  EXPECT_GT(seen, runs * 10) << "the geometry must put the target in view";
  const double low = ChiSquareQuantile(0.025, 3.0 * runs) / runs;
  const double high = ChiSquareQuantile(0.975, 3.0 * runs) / runs;
  EXPECT_GT(anees, low);
  EXPECT_LT(anees, high) << "ANEES " << anees << " bounds [" << low << ", "
                         << high << "]";
}

// With the UAV scenario's prior (30 m x 15 m horizontal, 15 m vertical) the
// first measurements are linearised up to ~3 sigma_z away from the truth and
// the filter ends slightly over-confident (ANEES 3.45 for 3 dof with this
// seed, the 97.5 % bound is 3.28); this pins the size of that effect.
TEST(UavEifTest, NeesWithTheScenarioPriorIsAtMostSlightlyOverconfident) {
  const int runs = 300;
  int seen = 0;
  const double anees = UavAnees(Eigen::Vector3d(30, 15, 15), runs, 23, &seen);
  EXPECT_GT(anees, ChiSquareQuantile(0.025, 3.0 * runs) / runs);
  EXPECT_LT(anees, 1.25 * 3.0) << "ANEES " << anees;
}

// The statistically linearised update with the scenario's prior (seed 23,
// 300 runs of 30 steps). Banked circles, the geometry of the planned
// missions (their observations are >= 60 m from nadir): not over-confident,
// ANEES below the 97.5 % chi2 bound (measured 2.57 for 3 dof, against 3.45
// for the standard update in NeesWithTheScenarioPriorIsAtMostSlightly
// Overconfident: the fitted Omega is conservative, pinned at >= 0.8 x 3).
// Level flight over the target, nadir inside the footprint: the standard
// update is off by two orders of magnitude (measured 559 for 3 dof), the
// statistical one keeps it to ~1.5 per dof (measured 4.54 for 3 dof; the
// azimuth wraps over the belief there, which no Gaussian captures).
TEST(UavEifTest, StatisticalLinearisationRemovesTheOverconfidence) {
  const int runs = 300;
  const double high = ChiSquareQuantile(0.975, 3.0 * runs) / runs;
  const Eigen::Vector3d prior_sd(30, 15, 15);
  int seen = 0;
  const double banked = UavAnees(prior_sd, runs, 23, &seen,
                                 UavGeometry::kBankedCircles, Statistical());
  EXPECT_GT(seen, runs * 10) << "the geometry must put the target in view";
  EXPECT_LT(banked, high) << "ANEES " << banked << ", 97.5 % bound " << high;
  EXPECT_GT(banked, 0.8 * 3.0) << "ANEES " << banked;
  const double level = UavAnees(prior_sd, runs, 23, &seen,
                                UavGeometry::kLevelOverhead, Statistical());
  EXPECT_GT(seen, runs * 10) << "the geometry must put the target in view";
  EXPECT_LT(level, 1.75 * 3.0) << "ANEES " << level;
  const double standard = UavAnees(prior_sd, runs, 23, &seen,
                                   UavGeometry::kLevelOverhead, EifOptions());
  EXPECT_GT(standard, 30.0 * level) << "ANEES " << standard;
}

TEST(UavEifTest, BadInputIsAnErrorAndChangesNothing) {
  UavTargetEif eif;
  int id;
  ASSERT_TRUE(
      eif.AddTarget(Eigen::Vector3d(0, 0, 0), Eigen::Matrix3d::Identity(), &id)
          .ok());
  CameraObservation good;
  good.target = id;
  good.sensor_state << 100, 0, 200, 0.3, 0, kPi;
  good.z << kPi, -1.2;
  good.sigma_rad = 0.1;
  CameraObservation nan = good, below = good, unknown = good;
  nan.z(1) = std::nan("");
  below.sensor_state.head<2>().setZero();  // straight above the estimate
  unknown.target = 3;
  for (const CameraObservation& o : {nan, below, unknown}) {
    const Status s = eif.Update({good, o});
    EXPECT_FALSE(s.ok());
    EXPECT_NE(s.message().find("observation 1"), std::string::npos)
        << s.message();
    EXPECT_EQ(eif.mean(id), Eigen::Vector3d(0, 0, 0));
    EXPECT_EQ(eif.information(id), Eigen::Matrix3d::Identity());
  }
  EXPECT_TRUE(eif.Update({good}).ok());
}

}  // namespace
}  // namespace splam
