// End-to-end tests of `splam lines`: a simulated world (outputs, summary keys,
// accuracy against the true walls), a real CARMEN log prefix with scan
// matching on and off (from ../shared/datasets; skipped with a message where
// it is absent), and flag errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "cli_test_util.h"

namespace splam {
namespace {

using cli_test::JsonNumber;
using cli_test::Result;
using cli_test::Slurp;
const auto RunSplam = cli_test::Run;

class LinesCliTest : public cli_test::ScratchDirTest {};

// The office world, one seed: every output, the summary keys, and a
// map that matches the walls (measured ATE 0.004 m, line errors 0.004 rad
// and 0.012 m; the bounds are ~5x that). Scan matching is off in simulation.
TEST_F(LinesCliTest, OfficeWorldWritesEveryOutput) {
  const Result r =
      RunSplam("lines --world office --seed 1 --out " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"map.svg", "world.svg", "summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / f)) << f;
  }
  const std::string json = Slurp(dir_ / "summary.json");
  for (const char* key : {"scans", "lines", "poses", "seconds", "final_cost",
                          "ate_m", "line_error_alpha_rad", "line_error_d_m",
                          "anees", "anees_low", "anees_high"}) {
    EXPECT_TRUE(std::isfinite(JsonNumber(json, key))) << key << " " << json;
  }
  EXPECT_EQ(JsonNumber(json, "scans"), 61);  // 3000 steps, a scan every 50
  EXPECT_GE(JsonNumber(json, "lines"), 8);
  EXPECT_LT(JsonNumber(json, "ate_m"), 0.02);
  EXPECT_LT(JsonNumber(json, "line_error_alpha_rad"), 0.02);
  EXPECT_LT(JsonNumber(json, "line_error_d_m"), 0.06);
  EXPECT_NE(json.find("\"scan_matching\": \"off\""), std::string::npos) << json;
  // The EKF beside it, on the same odometry and lines (seed 1: ATE 0.010 m,
  // ANEES 5.7, inside the single-run band [0.22, 9.35]).
  EXPECT_LT(JsonNumber(json, "ekf_ate_m"), 0.05) << json;
  EXPECT_GE(JsonNumber(json, "ekf_lines"), 8) << json;
  EXPECT_GT(JsonNumber(json, "ekf_anees"), JsonNumber(json, "anees_low"));
  EXPECT_LT(JsonNumber(json, "ekf_anees"), JsonNumber(json, "anees_high"));
}

// 20 seeds: both estimators' per-scan-averaged pose NEES inside the 95 %
// band (measured: smoother 3.74, EKF 3.51, band [2.02, 4.16]).
TEST_F(LinesCliTest, OfficeTwentySeedsSmootherAndEkfConsistent) {
  const Result r = RunSplam("lines --world office --seed 1 --runs 20 --out " +
                            dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  const double low = JsonNumber(json, "anees_low");
  const double high = JsonNumber(json, "anees_high");
  for (const char* key : {"anees", "ekf_anees"}) {
    EXPECT_GT(JsonNumber(json, key), low) << key << " " << json;
    EXPECT_LT(JsonNumber(json, key), high) << key << " " << json;
  }
  EXPECT_GT(JsonNumber(json, "ekf_nees_inside_fraction"), 0.5) << json;
}

// The first 150 scans of intel (0.8 s): with scan matching, most pairs are
// fused and the fused odometry alone is closer to the corrected poses than
// the noisy odometry (measured 0.99 m against 1.53 m); with it off no pair
// is matched, and the noisy odometry (same seed) is the same.
TEST_F(LinesCliTest, IntelPrefixScanMatchingOnAndOff) {
  const std::string log = std::string(SPLAM_SHARED_DATASETS_DIR) +
                          "/radish_corrected_logs/intel-corrected.log.gz";
  if (!std::filesystem::exists(log)) {
    GTEST_SKIP() << log << " is absent (the shared datasets are not here); "
                 << "skipping";
  }
  const std::string common =
      "lines --input " + log + " --max_scans 150 --seed 1 --out ";
  Result r = RunSplam(common + (dir_ / "on").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string json = Slurp(dir_ / "on" / "summary.json");
  EXPECT_EQ(JsonNumber(json, "scans"), 150) << json;
  EXPECT_NE(json.find("\"scan_matching\": \"on\""), std::string::npos);
  EXPECT_GT(JsonNumber(json, "scan_match_fused"), 100) << json;  // of 149
  const double matched = JsonNumber(json, "ate_scan_matched_odometry_m");
  const double odometry = JsonNumber(json, "ate_odometry_m");
  EXPECT_LT(matched, 0.8 * odometry) << json;
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "ate_m"))) << json;

  r = RunSplam(common + (dir_ / "off").string() + " --scan_matching off");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json = Slurp(dir_ / "off" / "summary.json");
  EXPECT_NE(json.find("\"scan_matching\": \"off\""), std::string::npos);
  // No matcher ran: none of its counts is written.
  EXPECT_EQ(json.find("scan_match_fused"), std::string::npos) << json;
  EXPECT_DOUBLE_EQ(JsonNumber(json, "ate_odometry_m"), odometry);  // seed 1
}

// The whole intel log (906 scans, about 4 s), seed 1: with loop closures and
// DCS on the lines (the real-log defaults) the trajectory is within the
// issue's 0.3 m of the corrected poses (measured 0.081 m); without loop
// closures it is not (measured 2.19 m).
TEST_F(LinesCliTest, IntelWithLoopClosuresMeetsTheAteTarget) {
  const std::string log = std::string(SPLAM_SHARED_DATASETS_DIR) +
                          "/radish_corrected_logs/intel-corrected.log.gz";
  if (!std::filesystem::exists(log)) {
    GTEST_SKIP() << log << " is absent (the shared datasets are not here); "
                 << "skipping";
  }
  const std::string common = "lines --input " + log + " --seed 1 --out ";
  Result r = RunSplam(common + (dir_ / "on").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string json = Slurp(dir_ / "on" / "summary.json");
  EXPECT_NE(json.find("\"loop_closure\": \"on\""), std::string::npos);
  EXPECT_GT(JsonNumber(json, "loop_closures"), 100) << json;
  const double with_loops = JsonNumber(json, "ate_m");
  EXPECT_LT(with_loops, 0.3) << json;
  r = RunSplam(common + (dir_ / "off").string() + " --loop_closure off");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json = Slurp(dir_ / "off" / "summary.json");
  EXPECT_EQ(json.find("loop_closures"), std::string::npos) << json;
  EXPECT_GT(JsonNumber(json, "ate_m"), 3.0 * with_loops) << json;
}

TEST_F(LinesCliTest, BadFlagsAreClearErrors) {
  Result r = RunSplam("lines --world office --scan_matching maybe --out " +
                      dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--scan_matching must be on or off"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --loop_closure maybe --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--loop_closure must be on or off"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --loop_radius -1 --out " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("search radius must be finite and > 0"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --losses landmark=magic --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--losses"), std::string::npos) << r.output;
  r = RunSplam("lines --input /nonexistent/x.log --out " + dir_.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("/nonexistent/x.log"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace splam
