// The EIF on real bearings: Roh's angulation dataset (a rotating IR sensor
// at 9 known positions, 4 beacons with ground truth). Each beacon is a
// target localised from the known sensor poses; position error and NEES are
// measured against the true beacons.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "datasets/roh_angulation_reader.h"
#include "factors/angle.h"
#include "factors/bearing_factor.h"
#include "factors/chi_square.h"
#include "solvers/eif.h"

namespace splam {
namespace {

// Least-squares intersection of bearing lines (the initial guess).
Eigen::Vector2d Triangulate(const RohAngulationDataset& d, int beacon) {
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (const auto& p : d.positions) {
    double mean = 0;
    for (const auto& row : p.bearings_rad) mean += row[beacon];
    const double phi = mean / p.bearings_rad.size() + p.sensor_pose(2);
    const Eigen::Vector2d n(-std::sin(phi), std::cos(phi));
    A += n * n.transpose();
    b += n * n.dot(p.sensor_pose.head<2>());
  }
  return A.ldlt().solve(b);
}

struct Outcome {
  double max_error_m = 0, nees_sum = 0;
};

// per_sample: every sample with its position-column standard deviation
// (sensor noise only). Otherwise one mean bearing per position with
// sigma_deg (covering the per-position biases of -2.7..+8.6 deg).
Outcome Localise(const RohAngulationDataset& d, bool per_sample,
                 double sigma_deg) {
  Outcome o;
  for (size_t j = 0; j < d.beacons.size(); ++j) {
    TargetEif eif;
    int id;
    EXPECT_TRUE(
        eif.AddTarget(Triangulate(d, j), Eigen::Matrix2d::Identity() / 9.0, &id)
            .ok());
    for (const auto& p : d.positions) {
      const double n = p.bearings_rad.size();
      double mean = 0, var = 0;
      for (const auto& row : p.bearings_rad) mean += row[j] / n;
      for (const auto& row : p.bearings_rad) {
        var += std::pow(WrapAngle(row[j] - mean), 2) / (n - 1);
      }
      std::vector<BearingObservation> obs;
      if (per_sample) {
        const double sigma = std::max(std::sqrt(var), 0.2 * kPi / 180);
        for (const auto& row : p.bearings_rad) {
          obs.push_back({id, p.sensor_pose, row[j], sigma});
        }
      } else {
        obs.push_back({id, p.sensor_pose, mean, sigma_deg * kPi / 180});
      }
      EXPECT_TRUE(eif.Update(obs).ok());
    }
    const Eigen::Vector2d e = eif.mean(id) - d.beacons[j];
    const double nees = e.dot(eif.information(id) * e);
    std::printf(
        "  beacon %zu (%.0f, %.0f): estimate (%.3f, %.3f) error %.3f m"
        "  sd (%.3f, %.3f) m  NEES %.2f\n",
        j, d.beacons[j].x(), d.beacons[j].y(), eif.mean(id).x(),
        eif.mean(id).y(), e.norm(), std::sqrt(eif.Covariance(id)(0, 0)),
        std::sqrt(eif.Covariance(id)(1, 1)), nees);
    o.max_error_m = std::max(o.max_error_m, e.norm());
    o.nees_sum += nees;
  }
  return o;
}

TEST(EifRealBearingsTest, RohAngulationBeacons) {
  const std::string dir =
      std::string(SPLAM_SHARED_DATASETS_DIR) + "/roh_angulation";
  if (!std::filesystem::exists(dir + "/landmark.csv")) {
    GTEST_SKIP() << dir << " is absent (shared datasets not mounted)";
  }
  RohAngulationDataset d;
  const Status s = ReadRohAngulation(dir, &d);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(d.beacons.size(), 4u);
  ASSERT_EQ(d.positions.size(), 9u);
  // The beacon a sensor reads must be the one ObserveBearing predicts:
  // within 15 deg at every position (the dataset's worst mean error is 8.6).
  for (const auto& p : d.positions) {
    for (size_t j = 0; j < 4; ++j) {
      const double h = ObserveBearing<double>(p.sensor_pose, d.beacons[j]);
      EXPECT_LT(std::abs(WrapAngle(p.bearings_rad[0][j] - h)), 15 * kPi / 180)
          << p.file << " beacon " << j;
    }
  }
  const double low = ChiSquareQuantile(0.025, 8),
               high = ChiSquareQuantile(0.975, 8);
  std::printf("per-sample sigma (noise only), 1800 bearings per beacon:\n");
  const Outcome noise_only = Localise(d, true, 0);
  std::printf(
      "  max error %.3f m, summed NEES %.1f (chi2(8) 95%%: %.1f..%.1f)\n",
      noise_only.max_error_m, noise_only.nees_sum, low, high);
  std::printf("one mean bearing per position, sigma 5 deg:\n");
  const Outcome with_bias = Localise(d, false, 5.0);
  std::printf(
      "  max error %.3f m, summed NEES %.1f (chi2(8) 95%%: %.1f..%.1f)\n",
      with_bias.max_error_m, with_bias.nees_sum, low, high);
  // Beacons 6 m apart from sensors 1.5-4.5 m away: a 5 deg bearing error is
  // ~0.3 m; nine fused positions give sd ~0.3 m per beacon (printed).
  EXPECT_LT(with_bias.max_error_m, 0.4);
  // Systematic per-position errors: trusting the sample noise alone is
  // grossly over-confident, the 5 deg model is not.
  EXPECT_GT(noise_only.nees_sum, high);
  EXPECT_LT(with_bias.nees_sum, high);
}

}  // namespace
}  // namespace splam
