// The simulated office scans that the loop-closure and correlative-matching
// tests share (tests/frontend/loop_closure_test.cc,
// correlative_matcher_test.cc).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <vector>

#include "datasets/internal/rng.h"
#include "datasets/laser_simulator.h"
#include "datasets/world.h"
#include "factors/laser_scan.h"
#include "factors/se2.h"

namespace splam {

// A simulated office history: scan 0 at pose A, scans 1..k-1 at a pose B far
// from A, scan k at `revisit` (the truth). `estimate_k` is where the
// estimate puts scan k.
struct History {
  std::vector<LaserScan> scans;
  std::vector<Eigen::Vector3d> poses;  // estimates
  Eigen::Vector3d truth_0_k;
};

class OfficeScansTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(BuiltinWorld("office", &world_).ok());
    LaserWorldRun run;
    ASSERT_TRUE(SimulateLaserWorld(world_, LaserWorldOptions(), 1, &run).ok());
    route_ = run.true_poses;
    ASSERT_GT(route_.size(), 40u);
  }

  LaserScan Scan(const Eigen::Vector3d& pose) {
    auto g = [this]() { return rng_.Gaussian(); };
    return SimulateScan(world_, pose, LaserOptions(), &g, nullptr);
  }

  History Make(const Eigen::Vector3d& a, const Eigen::Vector3d& revisit,
               const Eigen::Vector3d& estimate_k, int k) {
    History h;
    const Eigen::Vector3d b = route_[route_.size() / 2];
    h.scans.push_back(Scan(a));
    h.poses.push_back(a);
    const LaserScan far = Scan(b);
    for (int i = 1; i < k; ++i) {
      h.scans.push_back(far);
      h.poses.push_back(b);
    }
    h.scans.push_back(Scan(revisit));
    h.poses.push_back(estimate_k);
    h.truth_0_k = Between<double>(a, revisit);
    return h;
  }

  World world_;
  std::vector<Eigen::Vector3d> route_;
  internal::Rng rng_{21, 6};
};

}  // namespace splam
