#include "frontend/loop_closure.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <vector>

#include "datasets/internal/rng.h"
#include "datasets/laser_simulator.h"
#include "datasets/world.h"
#include "factors/chi_square.h"
#include "factors/se2.h"
#include "tests/frontend/office_scans.h"

namespace splam {
namespace {

using LoopClosureTest = OfficeScansTest;

// A revisit 0.3 m and 4 deg from scan 0, estimated with 0.25 m and 8 deg of
// drift: found from the turned guesses, and within 3 sigma of the truth.
TEST_F(LoopClosureTest, FindsADriftedRevisitWithinThreeSigma) {
  const double three_sigma = ChiSquareQuantile(0.9973, 3.0);
  int found = 0, inside = 0, tried = 0;
  for (size_t i = 3; i < route_.size() && tried < 8; i += 7) {
    const Eigen::Vector3d a = route_[i];
    if ((a.head<2>() - route_[route_.size() / 2].head<2>()).norm() < 6.0) {
      continue;  // B must not be a candidate
    }
    ++tried;
    const Eigen::Vector3d revisit =
        Compose<double>(a, Eigen::Vector3d(0.3, 0.0, 4.0 * kPi / 180.0));
    const Eigen::Vector3d drifted =
        revisit + Eigen::Vector3d(0.15, -0.2, 8.0 * kPi / 180.0);
    const History h = Make(a, revisit, drifted, 60);
    std::vector<LoopClosure> closures;
    LoopClosureStats stats;
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 LoopClosureOptions(), &closures, &stats)
                    .ok());
    EXPECT_EQ(stats.candidates, 1) << "only scan 0 is near";
    if (closures.empty()) continue;  // a corridor view: degenerate
    ASSERT_EQ(closures.size(), 1u);
    EXPECT_EQ(closures[0].from, 0);
    EXPECT_EQ(closures[0].to, 60);
    ++found;
    Eigen::Vector3d e = closures[0].T_from_to.T_a_b - h.truth_0_k;
    e(2) = WrapAngle(e(2));
    EXPECT_LT(e.head<2>().norm(), 0.03) << a.transpose();
    EXPECT_LT(std::abs(e(2)), 0.01) << a.transpose();
    inside +=
        e.dot(closures[0].T_from_to.covariance.inverse() * e) < three_sigma;
  }
  ASSERT_GE(tried, 5);
  EXPECT_GE(found, tried - 2) << "most office views are not corridors";
  EXPECT_GE(inside, found - 1);
}

// The revisit of the test above with its 0.25 m of position drift but no
// heading drift (the test above already finds it from the turned guesses
// under the default bound): within max_correction_m it is a closure, beyond
// it the match counts as too far (a slide) and nothing is returned.
TEST_F(LoopClosureTest, AMatchThatMovedBeyondTheMaxCorrectionIsDropped) {
  int checked = 0;
  for (size_t i = 3; i < route_.size() && checked < 3; i += 7) {
    const Eigen::Vector3d a = route_[i];
    if ((a.head<2>() - route_[route_.size() / 2].head<2>()).norm() < 6.0) {
      continue;
    }
    const Eigen::Vector3d revisit =
        Compose<double>(a, Eigen::Vector3d(0.3, 0.0, 4.0 * kPi / 180.0));
    const Eigen::Vector3d drifted = revisit + Eigen::Vector3d(0.15, -0.2, 0.0);
    const History h = Make(a, revisit, drifted, 60);
    LoopClosureOptions options;
    std::vector<LoopClosure> closures;
    LoopClosureStats stats;
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 options, &closures, &stats)
                    .ok());
    if (closures.empty()) continue;  // a corridor view: degenerate
    ++checked;
    const double moved = (closures[0].T_from_to.T_a_b.head<2>() -
                          Between<double>(h.poses[0], h.poses[60]).head<2>())
                             .norm();
    EXPECT_GT(moved, 0.2) << "the match corrected the drift";
    EXPECT_EQ(stats.too_far, 0);
    options.max_correction_m = 0.5 * moved;
    closures.clear();
    stats = LoopClosureStats();
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 options, &closures, &stats)
                    .ok());
    EXPECT_TRUE(closures.empty()) << a.transpose();
    EXPECT_EQ(stats.too_far, 1);
    EXPECT_EQ(stats.accepted, 0);
    EXPECT_EQ(stats.match_failed, 0);
  }
  EXPECT_EQ(checked, 3);
}

TEST_F(LoopClosureTest, GapRadiusAndHeadingDecideTheCandidates) {
  const Eigen::Vector3d a = route_[3];
  std::vector<LoopClosure> closures;
  LoopClosureStats stats;
  // Candidates of the newest scan k of Make(a, a, estimate_k, k).
  auto candidates = [&](const Eigen::Vector3d& estimate_k, int k) {
    const History h = Make(a, a, estimate_k, k);
    const int before = stats.candidates;
    EXPECT_TRUE(FindLoopClosures(h.scans, h.poses, k, ScanMatcherOptions(),
                                 LoopClosureOptions(), &closures, &stats)
                    .ok());
    return stats.candidates - before;
  };
  EXPECT_EQ(candidates(a, 40), 0);  // too recent: only 40 scans back
  EXPECT_EQ(candidates(a + Eigen::Vector3d(3.5, 0.0, 0.0), 60), 0);  // far
  EXPECT_EQ(candidates(a + Eigen::Vector3d(0.0, 0.0, 1.0), 60), 0);  // turned
  EXPECT_TRUE(closures.empty());
  EXPECT_EQ(stats.calls, 3);
  // The same place, in range: one candidate, one closure.
  EXPECT_EQ(candidates(a, 60), 1);
  EXPECT_EQ(closures.size(), 1u);
}

// A scan of another place put (by a wrong estimate) where scan 0 was: the
// match fails, is rejected or slid too far, and nothing is returned.
TEST_F(LoopClosureTest, ADifferentPlaceIsNotALoop) {
  const Eigen::Vector3d a = route_[3];
  int other_places = 0;
  for (size_t i = 0; i < route_.size(); i += 5) {
    const Eigen::Vector3d c = route_[i];
    if ((c.head<2>() - a.head<2>()).norm() < 4.0) continue;
    if ((c.head<2>() - route_[route_.size() / 2].head<2>()).norm() < 4.0) {
      continue;
    }
    ++other_places;
    History h = Make(a, c, a, 60);
    std::vector<LoopClosure> closures;
    LoopClosureStats stats;
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 LoopClosureOptions(), &closures, &stats)
                    .ok());
    EXPECT_EQ(stats.candidates, 1);
    EXPECT_TRUE(closures.empty()) << "scan of " << c.transpose()
                                  << " accepted as a loop to " << a.transpose();
    EXPECT_EQ(stats.match_failed + stats.rejected + stats.too_far, 1);
  }
  EXPECT_GE(other_places, 5);
}

// Scans 0..5 along the route (estimated right), scan 2's view half occluded
// (its left half has no returns), and a revisit of scan 2's place as scan 60,
// scan 2 the only candidate. Matched against scan 2 alone, half of the
// revisit finds nothing; against the submap of scans 0..5
// (submap_half_window 3; the reference stops short of the recent scans) it
// does, and the closure is accurate and within 3 sigma.
TEST_F(LoopClosureTest, SubmapOfTheCandidateSeesPastAnOcclusion) {
  const double three_sigma = ChiSquareQuantile(0.9973, 3.0);
  const Eigen::Vector3d b = route_[route_.size() / 2];
  int compared = 0, alone_found = 0;
  for (size_t i = 2; i + 6 < route_.size() && compared < 6; i += 9) {
    if ((route_[i].head<2>() - b.head<2>()).norm() < 8.0) continue;
    History h;
    for (size_t r = i; r < i + 6; ++r) {
      h.scans.push_back(Scan(route_[r]));
      h.poses.push_back(route_[r]);
    }
    for (int beam = 0; beam < h.scans[2].size(); ++beam) {
      if (h.scans[2].bearings_rad[beam] > 0) {
        h.scans[2].ranges_m[beam] = std::numeric_limits<double>::infinity();
      }
    }
    const LaserScan far = Scan(b);
    while (h.scans.size() < 60) {
      h.scans.push_back(far);
      h.poses.push_back(b);
    }
    const Eigen::Vector3d revisit = Compose<double>(
        route_[i + 2], Eigen::Vector3d(0.1, 0.05, 2.0 * kPi / 180.0));
    h.scans.push_back(Scan(revisit));
    h.poses.push_back(route_[i + 2]);
    LoopClosureOptions alone;
    alone.max_candidates = 1;  // scan 2, the nearest
    LoopClosureOptions submap = alone;
    submap.submap_half_window = 3;
    std::vector<LoopClosure> c_alone, c_submap;
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 alone, &c_alone, nullptr)
                    .ok());
    ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 60, ScanMatcherOptions(),
                                 submap, &c_submap, nullptr)
                    .ok());
    if (c_submap.empty()) continue;  // a corridor view: degenerate
    ++compared;
    ASSERT_EQ(c_submap[0].from, 2);
    EXPECT_GE(c_submap[0].inlier_fraction, 0.9) << route_[i].transpose();
    if (!c_alone.empty()) {
      ++alone_found;
      EXPECT_LT(c_alone[0].inlier_fraction, c_submap[0].inlier_fraction - 0.2)
          << route_[i].transpose();
    }
    const Eigen::Vector3d truth = Between<double>(route_[i + 2], revisit);
    Eigen::Vector3d e = c_submap[0].T_from_to.T_a_b - truth;
    e(2) = WrapAngle(e(2));
    EXPECT_LT(e.head<2>().norm(), 0.03) << route_[i].transpose();
    EXPECT_LT(std::abs(e(2)), 0.01);
    EXPECT_LT(e.dot(c_submap[0].T_from_to.covariance.inverse() * e),
              three_sigma);
  }
  EXPECT_GE(compared, 3);
  EXPECT_LT(alone_found, compared) << "scan 2 alone is half occluded";
}

// With min_gap_scans 1 the newest scan k may be the candidate's neighbour:
// its submap must stop before k, whose own returns would match it perfectly.
// Scans 0..5 of another place, all estimated where scan 6 is: no closure.
TEST_F(LoopClosureTest, SubmapNeverHoldsTheNewestScan) {
  const Eigen::Vector3d b = route_[route_.size() / 2];
  size_t i = 0;
  while (i < route_.size() && (route_[i].head<2>() - b.head<2>()).norm() < 6.0)
    ++i;
  ASSERT_LT(i, route_.size());
  const Eigen::Vector3d a = route_[i];
  History h;
  const LaserScan elsewhere = Scan(b);
  for (int j = 0; j < 6; ++j) {
    h.scans.push_back(elsewhere);
    h.poses.push_back(a);
  }
  h.scans.push_back(Scan(a));
  h.poses.push_back(a);
  LoopClosureOptions o;
  o.min_gap_scans = 1;
  o.submap_half_window = 5;
  o.heading_offsets = 0;
  std::vector<LoopClosure> closures;
  LoopClosureStats stats;
  ASSERT_TRUE(FindLoopClosures(h.scans, h.poses, 6, ScanMatcherOptions(), o,
                               &closures, &stats)
                  .ok());
  EXPECT_EQ(stats.candidates, 6);
  EXPECT_TRUE(closures.empty())
      << "scan 6 matched itself, from scan " << closures[0].from;
}

// A revisit whose estimate drifted 3.2 m and 15 deg: beyond the 3 m radius
// and ICP's basin, so only the wide search finds it, and only once a second
// scan confirms it. Both closures are then returned, each near the truth; with
// the wide search off there are none; a second match that disagrees with the
// first is not a confirmation.
TEST_F(LoopClosureTest, WideSearchFindsAndConfirmsALongDrift) {
  LoopClosureOptions o;
  o.wide_search = true;
  o.wide_quiet_path_m = 5.0;
  const Eigen::Vector3d drift(2.5, -2.0, 15.0 * kPi / 180.0);
  int tried = 0, confirmed = 0;
  for (size_t i = 3; i < route_.size() && tried < 8; i += 4) {
    const Eigen::Vector3d a = route_[i];
    const Eigen::Vector3d revisit =
        Compose<double>(a, Eigen::Vector3d(0.3, 0.1, 0.05));
    const Eigen::Vector3d estimate = Compose<double>(revisit, drift);
    if ((estimate.head<2>() - route_[route_.size() / 2].head<2>()).norm() <
        6.5) {
      continue;  // B must not be a candidate (r is at most 6 m)
    }
    ++tried;
    History h = Make(a, revisit, estimate, 60);
    // Scan 61, 0.25 m on; the estimate carries the same drift.
    const Eigen::Vector3d step(0.25, 0.0, 0.02);
    const Eigen::Vector3d revisit2 = Compose<double>(revisit, step);
    h.scans.push_back(Scan(revisit2));
    h.poses.push_back(Compose<double>(h.poses[60], step));
    std::vector<LoopClosure> closures;
    LoopClosureStats stats;
    const ScanMatcherOptions m;
    ASSERT_TRUE(
        FindLoopClosures(h.scans, h.poses, 60, m, o, &closures, &stats).ok());
    EXPECT_TRUE(closures.empty()) << "one wide match is only pending";
    EXPECT_GE(stats.wide_candidates, 1);
    // The same scan again does not confirm itself.
    ASSERT_TRUE(
        FindLoopClosures(h.scans, h.poses, 60, m, o, &closures, &stats).ok());
    EXPECT_TRUE(closures.empty()) << "a match confirmed itself";
    ASSERT_TRUE(
        FindLoopClosures(h.scans, h.poses, 61, m, o, &closures, &stats).ok());
    if (closures.empty()) continue;  // a corridor view: ambiguous
    ++confirmed;
    ASSERT_EQ(closures.size(), 2u);
    EXPECT_EQ(stats.wide_accepted, 2);
    EXPECT_EQ(stats.last_closure_scan, 61);
    EXPECT_LT(stats.pending.from, 0) << "the pending match was used";
    const Eigen::Vector3d truth[] = {Between<double>(a, revisit),
                                     Between<double>(a, revisit2)};
    for (int c = 0; c < 2; ++c) {
      EXPECT_EQ(closures[c].from, 0);
      EXPECT_EQ(closures[c].to, 60 + c);
      Eigen::Vector3d e = closures[c].T_from_to.T_a_b - truth[c];
      e(2) = WrapAngle(e(2));
      EXPECT_LT(e.head<2>().norm(), 0.05) << a.transpose();
      EXPECT_LT(std::abs(e(2)), 0.01) << a.transpose();
    }
    // Off: nothing.
    LoopClosureOptions off = o;
    off.wide_search = false;
    std::vector<LoopClosure> none;
    LoopClosureStats off_stats;
    for (int k : {60, 61}) {
      ASSERT_TRUE(
          FindLoopClosures(h.scans, h.poses, k, m, off, &none, &off_stats)
              .ok());
    }
    EXPECT_TRUE(none.empty());
    EXPECT_EQ(off_stats.wide_candidates, 0);
    // The estimate of scan 61 moved 1 m: the two matches now disagree with
    // it, so the second replaces the first as pending.
    History moved = h;
    moved.poses[61] =
        Compose<double>(h.poses[60], step + Eigen::Vector3d(1.0, 0, 0));
    std::vector<LoopClosure> unconfirmed;
    LoopClosureStats u;
    for (int k : {60, 61}) {
      ASSERT_TRUE(
          FindLoopClosures(moved.scans, moved.poses, k, m, o, &unconfirmed, &u)
              .ok());
    }
    EXPECT_TRUE(unconfirmed.empty());
    EXPECT_EQ(u.wide_unconfirmed, 1);
    EXPECT_EQ(u.pending.to, 61);
  }
  ASSERT_GE(tried, 4);
  EXPECT_GE(confirmed, tried / 2) << "corridor views are ambiguous, not most";
}

TEST_F(LoopClosureTest, BadInputIsAnError) {
  const Eigen::Vector3d a = route_[3];
  History h = Make(a, a, a, 60);
  std::vector<LoopClosure> closures;
  const ScanMatcherOptions m;
  EXPECT_FALSE(FindLoopClosures(h.scans, h.poses, 61, m, LoopClosureOptions(),
                                &closures, nullptr)
                   .ok());
  EXPECT_FALSE(FindLoopClosures(h.scans, h.poses, -1, m, LoopClosureOptions(),
                                &closures, nullptr)
                   .ok());
  std::vector<Eigen::Vector3d> short_poses(h.poses.begin(),
                                           h.poses.begin() + 10);
  const Status s = FindLoopClosures(h.scans, short_poses, 60, m,
                                    LoopClosureOptions(), &closures, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("out of range"), std::string::npos) << s.message();
  History nan = h;
  nan.poses[0](2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(FindLoopClosures(nan.scans, nan.poses, 60, m,
                                LoopClosureOptions(), &closures, nullptr)
                   .ok());
  nan = h;
  nan.poses[60](0) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(FindLoopClosures(nan.scans, nan.poses, 60, m,
                                LoopClosureOptions(), &closures, nullptr)
                   .ok());
  LoopClosureOptions bad;
  bad.search_radius_m = 0.0;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_FALSE(
      FindLoopClosures(h.scans, h.poses, 60, m, bad, &closures, nullptr).ok());
  bad = LoopClosureOptions();
  bad.min_inlier_fraction = 1.5;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = LoopClosureOptions();
  bad.max_correction_m = 0.0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("max correction"), std::string::npos) << error;
  bad.max_correction_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.IsValid(&error));
  bad.max_correction_m = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(bad.IsValid(&error)) << "inf: no bound";
  bad = LoopClosureOptions();
  bad.heading_offsets = -1;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = LoopClosureOptions();
  bad.wide_max_ambiguity = 1.5;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = LoopClosureOptions();
  bad.wide_confirm_scans = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  bad = LoopClosureOptions();
  bad.submap_half_window = -1;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("submap half window"), std::string::npos) << error;
  bad = LoopClosureOptions();
  bad.wide_every_scans = 6;  // > wide_confirm_scans: never confirmed
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("could never confirm"), std::string::npos) << error;
  // A pose the wide search would read (within the 50-scan gap) is checked.
  nan = h;
  nan.poses[40](1) = std::numeric_limits<double>::quiet_NaN();
  const Status gap = FindLoopClosures(nan.scans, nan.poses, 60, m,
                                      LoopClosureOptions(), &closures, nullptr);
  ASSERT_FALSE(gap.ok());
  EXPECT_NE(gap.message().find("pose of scan 40"), std::string::npos)
      << gap.message();
  bad = LoopClosureOptions();
  bad.correlative.sigma_m = -1.0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("correlative matching"), std::string::npos) << error;
  EXPECT_TRUE(closures.empty()) << "no error left a closure behind";
}

}  // namespace
}  // namespace splam
