#include "solvers/line_slam.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <map>

#include "datasets/laser_simulator.h"
#include "factors/chi_square.h"
#include "factors/motion_model.h"

namespace splam {
namespace {

struct Sim {
  World world;
  LaserWorldRun run;
  LineSlam::Labeler labels;
};

Sim Simulate(const std::string& name, uint32_t seed, int steps = 3000) {
  Sim sim;
  EXPECT_TRUE(BuiltinWorld(name, &sim.world).ok());
  LaserWorldOptions opt;
  opt.steps = steps;
  EXPECT_TRUE(SimulateLaserWorld(sim.world, opt, seed, &sim.run).ok());
  return sim;
}

// Majority true line of the beams of an extracted line (-1: none).
int64_t Label(const Sim& sim, int k, const LineObservation& l) {
  std::map<int, int> count;
  int total = 0;
  for (int b = l.first_beam; b <= l.last_beam; ++b) {
    const int w = sim.run.hit_wall[k][b];
    if (w < 0) continue;
    ++count[sim.world.line_of_wall[w]];
    ++total;
  }
  for (const auto& [line, c] : count) {
    if (2 * c > total) return line;
  }
  return -1;
}

// Runs line SLAM; returns the NEES of the newest pose after every scan.
std::vector<double> RunSlam(const Sim& sim, LineSlam* slam, bool known,
                            const std::vector<LaserScan>* scans = nullptr) {
  const std::vector<LaserScan>& s = scans != nullptr ? *scans : sim.run.scans;
  LineSlam::Labeler labels = [&sim](int k, const LineObservation& l) {
    return Label(sim, k, l);
  };
  EXPECT_TRUE(slam->Start(sim.run.true_poses[0], s[0], &labels, known).ok());
  std::vector<double> nees;
  for (size_t k = 1; k < s.size(); ++k) {
    const RelativePoseWithCovariance& odo = sim.run.odometry[k - 1];
    Status st = slam->AddScan(odo.T_a_b, RelativePoseFactorInformation(odo),
                              s[k], &labels, known);
    EXPECT_TRUE(st.ok()) << st.message();
    Eigen::MatrixXd cov;
    if (slam->smoother()
            .MarginalCovariance({static_cast<PoseId>(k)}, {}, &cov)
            .ok()) {
      Eigen::Vector3d e = slam->smoother().Pose(k) - sim.run.true_poses[k];
      e(2) = WrapAngle(e(2));
      nees.push_back(e.dot(cov.inverse() * e));
    }
  }
  slam->Finish();
  return nees;
}

TEST(LineSlamTest, NearestNeighbourMapsEveryWallOnceWithoutDuplicates) {
  // The office has walls at alpha = pi (x = -8 and x = -3), where alpha
  // wraps: they must not be mapped twice.
  for (uint32_t seed : {1u, 2u, 3u}) {
    const Sim sim = Simulate("office", seed);
    LineSlam slam;
    RunSlam(sim, &slam, /*known=*/false);
    std::map<int64_t, int> features_per_line;
    for (LandmarkId id : slam.features()) {
      const auto& votes = slam.votes().at(id);
      int64_t best = -1;
      int best_count = 0, total = 0;
      for (const auto& [label, c] : votes) {
        total += c;
        if (c > best_count) best = label, best_count = c;
      }
      // Every feature is one true wall (no mixed associations).
      EXPECT_EQ(best_count, total) << "seed " << seed << " feature " << id;
      ++features_per_line[best];
    }
    // Collinear walls far apart along one infinite line (a corridor wall
    // broken by doorways) may be separate features (the segment gate); a
    // duplicate is two features of one line whose mapped extents overlap.
    std::map<int64_t, std::vector<LandmarkId>> by_line;
    for (LandmarkId id : slam.features()) {
      by_line[slam.votes().at(id).begin()->first].push_back(id);
    }
    for (const auto& [line, ids] : by_line) {
      const Eigen::Vector2d t = sim.world.lines[line];
      const Eigen::Vector2d dir(-std::sin(t(0)), std::cos(t(0)));
      for (size_t a = 0; a < ids.size(); ++a) {
        for (size_t b = a + 1; b < ids.size(); ++b) {
          for (const Segment2& sa : *slam.segments().Segments(ids[a])) {
            for (const Segment2& sb : *slam.segments().Segments(ids[b])) {
              const double a0 = std::min(dir.dot(sa.a), dir.dot(sa.b));
              const double a1 = std::max(dir.dot(sa.a), dir.dot(sa.b));
              const double b0 = std::min(dir.dot(sb.a), dir.dot(sb.b));
              const double b1 = std::max(dir.dot(sb.a), dir.dot(sb.b));
              EXPECT_TRUE(a1 < b0 + 0.2 || b1 < a0 + 0.2)
                  << "seed " << seed << ": true line " << line << " (alpha "
                  << t(0) << ") mapped twice over [" << a0 << ", " << a1
                  << "] and [" << b0 << ", " << b1 << "]";
            }
          }
        }
      }
    }
    EXPECT_GE(features_per_line.size(), 8u);
    // Mapped lines agree with the true walls within their covariance.
    for (LandmarkId id : slam.features()) {
      const int64_t line = slam.votes().at(id).begin()->first;
      Eigen::Vector2d l = slam.smoother().Landmark(id);
      const Eigen::Vector2d t = sim.world.lines[line];
      if (std::abs(WrapAngle(l(0) - t(0))) > kPi / 2) {
        l = Eigen::Vector2d(WrapAngle(l(0) + kPi), -l(1));
      }
      Eigen::Vector2d e(WrapAngle(l(0) - t(0)), l(1) - t(1));
      if (slam.smoother().Landmark(id)(1) * l(1) < 0) e(1) = -e(1);  // flipped
      Eigen::MatrixXd cov;
      ASSERT_TRUE(slam.smoother().MarginalCovariance({}, {id}, &cov).ok());
      // Within the 99.99 % ellipse of the line's own marginal covariance.
      EXPECT_LT(e.dot(cov.inverse() * e), ChiSquareQuantile(0.9999, 2.0))
          << "feature " << id << " seed " << seed << " error " << e.transpose();
    }
  }
}

TEST(LineSlamTest, PoseNeesIsInsideTheBandOverTenSeeds) {
  const int runs = 10;
  std::vector<double> sum;
  for (int r = 0; r < runs; ++r) {
    const Sim sim = Simulate("office", 100 + r);
    LineSlam slam;
    const std::vector<double> nees = RunSlam(sim, &slam, false);
    ASSERT_EQ(nees.size(), sim.run.scans.size() - 1);
    if (sum.empty()) sum.assign(nees.size(), 0.0);
    for (size_t k = 0; k < nees.size(); ++k) sum[k] += nees[k] / runs;
  }
  double anees = 0;
  for (double v : sum) anees += v / sum.size();
  // The mean over runs of chi2(3) NEES: 95 % band chi2(3R)/R.
  EXPECT_GT(anees, ChiSquareQuantile(0.025, 3.0 * runs) / runs);
  EXPECT_LT(anees, ChiSquareQuantile(0.975, 3.0 * runs) / runs);
}

TEST(LineSlamTest, SpuriousLineInOneScanDoesNotMoveAnyPose) {
  const Sim sim = Simulate("office", 4, 1500);
  // Reference: scan 10 with beams 0..60 blanked (no return).
  std::vector<LaserScan> blank = sim.run.scans;
  for (int i = 0; i <= 60; ++i) blank[10].ranges_m[i] = blank[10].max_range_m;
  LineSlam clean;
  RunSlam(sim, &clean, false, &blank);
  // The same, but beams 0..60 see a fake straight wall 1.5 m away that
  // exists in no other scan.
  std::vector<LaserScan> scans = blank;
  LaserScan& s = scans[10];
  for (int i = 0; i <= 60; ++i) {
    const double b = s.bearings_rad[i];
    s.ranges_m[i] = 1.5 / std::cos(b - (-1.2));
  }
  LineSlam dirty;
  RunSlam(sim, &dirty, false, &scans);
  EXPECT_GE(dirty.stats().tentative_deleted,
            clean.stats().tentative_deleted + 1);
  EXPECT_EQ(dirty.features().size(), clean.features().size());
  for (int k = 0; k < clean.smoother().num_poses(); ++k) {
    EXPECT_LT((dirty.smoother().Pose(k) - clean.smoother().Pose(k)).norm(),
              1e-9)
        << "pose " << k;
  }
}

TEST(LineSlamTest, SegmentMapFollowsTheLines) {
  const Sim sim = Simulate("divider", 5, 2000);
  LineSlam slam;
  RunSlam(sim, &slam, false);
  ASSERT_GT(slam.segments().num_segments(), 0);
  for (LandmarkId id : slam.features()) {
    const Eigen::Vector2d l = slam.smoother().Landmark(id);
    const Eigen::Vector2d n(std::cos(l(0)), std::sin(l(0)));
    const auto* segs = slam.segments().Segments(id);
    ASSERT_NE(segs, nullptr);
    for (const Segment2& seg : *segs) {
      EXPECT_NEAR(n.dot(seg.a), l(1), 1e-9);  // re-projected (eq. 5.4)
      EXPECT_NEAR(n.dot(seg.b), l(1), 1e-9);
    }
  }
}

TEST(LineSlamTest, KnownAssociationAndErrors) {
  const Sim sim = Simulate("office", 6, 600);
  LineSlam slam;
  RunSlam(sim, &slam, true);
  for (const auto& [id, votes] : slam.votes()) EXPECT_EQ(votes.size(), 1u);
  LineSlam bad;
  EXPECT_FALSE(bad.AddScan(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(),
                           sim.run.scans[0])
                   .ok());  // before Start
  ASSERT_TRUE(bad.Start(Eigen::Vector3d::Zero(), sim.run.scans[0]).ok());
  Status s = bad.AddScan(Eigen::Vector3d::Zero(), -Eigen::Matrix3d::Identity(),
                         sim.run.scans[1]);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("scan 1"), std::string::npos);
  EXPECT_FALSE(bad.AddScan(Eigen::Vector3d(NAN, 0, 0),
                           Eigen::Matrix3d::Identity(), sim.run.scans[1])
                   .ok());
  EXPECT_FALSE(
      bad.Start(Eigen::Vector3d::Zero(), sim.run.scans[0]).ok());  // twice
}

// The wall model adds the same covariance to every extracted line as
// AddWallModelError, and bad sigmas are refused by name.
TEST(LineSlamTest, WallModelErrorIsAddedAndBadSigmasAreRefused) {
  LineSlamOptions o;
  o.extra_sigma_alpha_rad = 0.01;
  o.extra_sigma_d_m = 0.05;
  o.wall_sigma_m = 0.02;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  LineObservation l;
  l.line = Eigen::Vector2d(0.5, 2.0);
  const Eigen::Vector2d n(std::cos(0.5), std::sin(0.5)), u(-n(1), n(0));
  l.endpoint_a = 2.0 * n + 1.0 * u;
  l.endpoint_b = 2.0 * n + 3.5 * u;
  l.covariance = Eigen::Vector2d(1e-6, 4e-6).asDiagonal();
  std::vector<LineObservation> lines = {l};
  AddWallModelError(o, &lines);
  const Eigen::Matrix2d expected =
      l.covariance + Eigen::Vector2d(1e-4, 25e-4).asDiagonal().toDenseMatrix() +
      WallDeviationCovariance(l.line, l.endpoint_a, l.endpoint_b, 0.02);
  EXPECT_LT((lines[0].covariance - expected).norm(), 1e-15);
  const Sim sim = Simulate("office", 1, 60);
  for (double bad : {-0.01, static_cast<double>(NAN),
                     std::numeric_limits<double>::infinity()}) {
    o.wall_sigma_m = bad;
    EXPECT_FALSE(o.IsValid(&error)) << bad;
    EXPECT_NE(error.find("wall_sigma_m"), std::string::npos) << error;
    LineSlam slam(o);
    EXPECT_FALSE(slam.Start(Eigen::Vector3d::Zero(), sim.run.scans[0]).ok());
  }
}

// Finish() re-derives the segment map from every observed segment at the
// final estimate. In the office the poses are right to a few cm, so at the
// default 0.15 m almost every piece is kept; infinity keeps all of them, and
// a bound below the range noise drops every piece (their end points are
// never exactly on the line), leaving an empty map but the same features.
TEST(LineSlamTest, FinishRederivesTheSegmentMapAtTheFinalEstimate) {
  const Sim sim = Simulate("office", 3, 1500);
  LineSlamOptions o;
  LineSlam kept(o);
  RunSlam(sim, &kept, true);
  o.final_segment_max_offset_m = std::numeric_limits<double>::infinity();
  LineSlam all(o);
  RunSlam(sim, &all, true);
  o.final_segment_max_offset_m = 1e-9;
  LineSlam none(o);
  RunSlam(sim, &none, true);
  EXPECT_EQ(all.segments_dropped(), 0);
  ASSERT_GT(none.segments_dropped(), 0);
  EXPECT_EQ(none.segments().num_segments(), 0);
  EXPECT_EQ(none.features(), all.features());
  EXPECT_LE(kept.segments_dropped(), none.segments_dropped() / 50)
      << "office poses are right to cm";
  double kept_length = 0, all_length = 0;
  for (LandmarkId id : all.features()) {
    kept_length += kept.segments().Length(id);
    all_length += all.segments().Length(id);
  }
  EXPECT_GT(kept_length, 0.95 * all_length);
  EXPECT_LE(kept_length, all_length + 1e-9);
  // Nearest-neighbour association (tentative features' buffered segments,
  // lines that joined a feature at confirmation): the same bounds against
  // its own run with every piece kept. Measured: 0 dropped with known
  // association and with NN, 129 of 129 at 1e-9 m.
  LineSlam nn((LineSlamOptions()));
  RunSlam(sim, &nn, false);
  LineSlamOptions keep_all;
  keep_all.final_segment_max_offset_m = std::numeric_limits<double>::infinity();
  LineSlam nn_all(keep_all);
  RunSlam(sim, &nn_all, false);
  ASSERT_EQ(nn.features(), nn_all.features());
  double nn_length = 0, nn_all_length = 0;
  for (LandmarkId id : nn.features()) {
    nn_length += nn.segments().Length(id);
    nn_all_length += nn_all.segments().Length(id);
  }
  EXPECT_GT(nn_all_length, 0);
  EXPECT_EQ(nn_all.segments_dropped(), 0);
  EXPECT_LE(nn.segments_dropped(), none.segments_dropped() / 50);
  EXPECT_GT(nn_length, 0.95 * nn_all_length);
  // Finish is terminal.
  EXPECT_FALSE(nn.AddScan(sim.run.odometry[0].T_a_b,
                          Eigen::Matrix3d::Identity(), sim.run.scans[1])
                   .ok());
  for (double bad : {0.0, -1.0, static_cast<double>(NAN)}) {
    o.final_segment_max_offset_m = bad;
    std::string error;
    EXPECT_FALSE(o.IsValid(&error)) << bad;
    EXPECT_NE(error.find("final_segment_max_offset_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace splam
