// End-to-end tests of `splam lines`: a simulated world (outputs, summary keys,
// accuracy against the true walls), a real CARMEN log prefix with scan
// matching on and off (from ../shared/datasets; skipped with a message where
// it is absent), and flag errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.h"

namespace splam {
namespace {

using cli_test::JsonNumber;
using cli_test::Result;
using cli_test::Slurp;
const auto RunSplam = cli_test::Run;

// The timestamps of a TUM trajectory file's rows.
std::vector<double> TumTimes(const std::filesystem::path& path) {
  std::istringstream tum(cli_test::Slurp(path));
  std::vector<double> times;
  std::string row;
  while (std::getline(tum, row)) {
    if (!row.empty() && row[0] != '#') times.push_back(std::stod(row));
  }
  return times;
}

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
  for (const char* key :
       {"scans", "lines", "poses", "seconds", "final_cost", "ate_m",
        "line_error_alpha_rad", "line_error_d_m", "anees", "anees_low",
        "anees_high", "segment_crossings", "segments_dropped",
        "line_chi2_median", "line_chi2_p90", "wall_sigma_m"}) {
    EXPECT_TRUE(std::isfinite(JsonNumber(json, key))) << key << " " << json;
  }
  EXPECT_EQ(JsonNumber(json, "scans"), 61);  // 3000 steps, a scan every 50
  // Straight simulated walls: no wall model, and a map without crossings
  // whose pieces all lie on their lines (measured: 0 dropped).
  EXPECT_EQ(JsonNumber(json, "wall_sigma_m"), 0.0);
  EXPECT_EQ(JsonNumber(json, "segment_crossings"), 0) << json;
  EXPECT_LE(JsonNumber(json, "segments_dropped"), 2) << json;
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
// the noisy odometry (measured 1.18 m against 1.53 m); with it off no pair
// is matched, and the noisy odometry (same seed) is the same. It was 0.99 m
// before corridor matches: per pair their heading is better than the
// odometry's (RMS 0.55 against 1.02 deg over the 18 of this prefix), but
// on average they turn 0.26 deg per pair more than the corrected poses do
// (the other matches 0.10), and dead reckoning adds that up.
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
  EXPECT_LT(matched, 0.9 * odometry) << json;
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "ate_m"))) << json;
  // Simulated odometry has no turn gain to measure; none may be given.
  EXPECT_EQ(json.find("odometry_turn_gain"), std::string::npos) << json;
  r = RunSplam(common + (dir_ / "gain").string() + " --odometry_turn_gain 1.1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("applies to raw wheel odometry"), std::string::npos)
      << r.output;

  r = RunSplam(common + (dir_ / "off").string() + " --scan_matching off");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json = Slurp(dir_ / "off" / "summary.json");
  EXPECT_NE(json.find("\"scan_matching\": \"off\""), std::string::npos);
  // No matcher ran: none of its counts is written.
  EXPECT_EQ(json.find("scan_match_fused"), std::string::npos) << json;
  EXPECT_DOUBLE_EQ(JsonNumber(json, "ate_odometry_m"), odometry);  // seed 1
}

// The whole intel log (906 scans, about 8 s), seed 1: with loop closures and
// DCS on the lines (the real-log defaults) the trajectory is within the
// issue's 0.3 m of the corrected poses (measured 0.067 m). Without loop
// closures it is further off (measured 0.115 m; 2.19 m before the corridor
// matches, whose smaller drift lets the line features close the loops: 78
// features instead of 139).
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
  EXPECT_GT(JsonNumber(json, "ate_m"), 1.3 * with_loops) << json;
}

// Skips with a message when the shared dataset `relative` is absent.
#define SPLAM_SHARED_LOG_OR_SKIP(var, relative)                              \
  const std::string var =                                                    \
      std::string(SPLAM_SHARED_DATASETS_DIR) + "/" + relative;               \
  if (!std::filesystem::exists(var)) {                                       \
    GTEST_SKIP() << var << " is absent (the shared datasets are not here); " \
                 << "skipping";                                              \
  }

// freiburg-079, seed 12, the first 1000 scans (about 11 s): scan 960's loop
// match against scan 827 slid 2.2 m along a corridor from a guess that was
// right to 0.1 m, and that closure moved 700 poses by 1.5 m (ATE 0.64 m,
// measured; 0.67 m over the whole log). With the default
// --loop_max_correction 1 the match is dropped as too far and the trajectory
// is within the 0.3 m (measured 0.079 m; 0.072 m over the whole log).
TEST_F(LinesCliTest, FreiburgLoopMatchThatSlidAlongACorridorIsDropped) {
  SPLAM_SHARED_LOG_OR_SKIP(
      log, "radish_corrected_logs/freiburg-079-corrected.log.gz");
  // At --wall_sigma 0, where it was found: with the wall model (the
  // default since) the same prefix no longer makes that match (measured
  // 0.081 m without the bound).
  const std::string common = "lines --input " + log +
                             " --seed 12 --max_scans 1000 --wall_sigma 0 "
                             "--out ";
  Result r = RunSplam(common + (dir_ / "bounded").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string json = Slurp(dir_ / "bounded" / "summary.json");
  EXPECT_GE(JsonNumber(json, "loop_matches_too_far"), 1) << json;
  EXPECT_EQ(JsonNumber(json, "loop_max_correction_m"), 1.0) << json;
  const double bounded = JsonNumber(json, "ate_m");
  EXPECT_LT(bounded, 0.3) << json;
  r = RunSplam(common + (dir_ / "unbounded").string() +
               " --loop_max_correction inf");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json = Slurp(dir_ / "unbounded" / "summary.json");
  EXPECT_NE(json.find("\"loop_max_correction_m\": null"), std::string::npos)
      << "no bound is written as null: " << json;
  EXPECT_EQ(JsonNumber(json, "loop_matches_too_far"), 0) << json;
  EXPECT_GT(JsonNumber(json, "ate_m"), 0.3) << json;
  EXPECT_GT(JsonNumber(json, "ate_m"), 3.0 * bounded) << json;
}

// Duke loop5 (raw odometry, 251 scans, under 1 s; no reference trajectory).
// With the reader's laser offset and scan lag and the corridor matches, the
// loop's end meets its start without any loop closure: measured 5262 cells
// of 5 cm hit by the returns at the estimate (5190 with the wall model of
// 2026-12-23), 5982 without the corridor
// matches (--scan_match_slide_sigma 0), 11073 at dead reckoning. The end
// stops 5 m short of the start, in a corridor whose doors repeat: the wide
// search's best match there, 6 m along it, is a look-alike (the pipeline
// before the reader's fixes accepted it and the map got less sharp), so no
// closure may be accepted.
TEST_F(LinesCliTest, DukeLoopMeetsItsStartWithoutAFalseClosure) {
  SPLAM_SHARED_LOG_OR_SKIP(log, "dpslam_duke_loop5/loop5.log");
  const std::string common = "lines --input " + log + " --out ";
  Result r = RunSplam(common + (dir_ / "on").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string on = Slurp(dir_ / "on" / "summary.json");
  EXPECT_EQ(JsonNumber(on, "loop_closures"), 0) << on;
  EXPECT_GT(JsonNumber(on, "wide_loop_searches"), 0) << on;  // 6, measured
  // Measured 81 corridor matches and 1 disagreement of 250 pairs.
  EXPECT_GT(JsonNumber(on, "scan_match_fused_corridor"), 50) << on;
  EXPECT_LT(JsonNumber(on, "scan_match_disagrees_with_odometry"), 10) << on;
  EXPECT_LT(JsonNumber(on, "cloud_cells"),
            0.55 * JsonNumber(on, "cloud_cells_odometry"))
      << on;
  // Duke's odometry turns correctly: the measured gain is 0.988 (45 turns).
  EXPECT_NE(on.find("\"odometry_turn_gain_mode\": \"auto\""), std::string::npos)
      << on;
  EXPECT_GT(JsonNumber(on, "odometry_turn_gain_pairs"), 30) << on;
  EXPECT_NEAR(JsonNumber(on, "odometry_turn_gain"), 1.0, 0.03) << on;
  // DCS rejects few of the lines it keeps (1 of 24, measured; 0 of 23 with
  // the wall model).
  EXPECT_LE(JsonNumber(on, "lines_rejected"), 0.2 * JsonNumber(on, "lines"))
      << on;
  r = RunSplam(common + (dir_ / "rigid").string() +
               " --scan_match_slide_sigma 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string rigid = Slurp(dir_ / "rigid" / "summary.json");
  EXPECT_EQ(JsonNumber(rigid, "scan_match_fused_corridor"), 0) << rigid;
  EXPECT_LT(JsonNumber(on, "cloud_cells"),
            0.95 * JsonNumber(rigid, "cloud_cells"))
      << on << rigid;
  // Matching each scan against the previous 10 (the default) sharpens the
  // map over the previous scan alone: measured 5262 against 5537 cells.
  r = RunSplam(common + (dir_ / "pairs").string() + " --scan_match_submap 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string pairs = Slurp(dir_ / "pairs" / "summary.json");
  EXPECT_EQ(JsonNumber(on, "scan_match_submap"), 10) << on;
  EXPECT_EQ(JsonNumber(pairs, "scan_match_submap"), 0) << pairs;
  EXPECT_LT(JsonNumber(on, "cloud_cells"),
            0.98 * JsonNumber(pairs, "cloud_cells"))
      << on << pairs;
  // Duke's log has no times: trajectory.tum counts records, increasing, one
  // row per used scan.
  const std::vector<double> indices = TumTimes(dir_ / "on" / "trajectory.tum");
  EXPECT_EQ(indices.size(), JsonNumber(on, "scans")) << on;
  for (size_t k = 0; k < indices.size(); ++k) {
    EXPECT_EQ(indices[k], std::floor(indices[k])) << k;
    if (k > 0) {
      EXPECT_GT(indices[k], indices[k - 1]) << k;
    }
  }
  const std::string svg = Slurp(dir_ / "on" / "map.svg");
  EXPECT_NE(svg.find("all scans (at the estimate)"), std::string::npos);
  EXPECT_NE(svg.find("first 20 scans"), std::string::npos);
  EXPECT_NE(svg.find("last 20 scans"), std::string::npos);
}

// Mines exp1 (raw wheel ticks, 205 scans, under 1 s): with the reader's
// 1.5-line lag of the scans behind the ticks, scan matches and odometry
// agree (measured: 20 of 184 matches disagreed; 99 of 204 with the ticks of
// the scan's own line), and the turn terms of the odometry noise sharpen
// the map: measured 6603 cells and 14 disagreements (with the reader's
// de-skew and the turn gain), against 6950 and 31 with
// --odometry_noise_turn_fraction 0 (heading) and 6691 and 15 with
// --odometry_noise_turn_m_per_rad 0 (x and y; without it more matches of the
// turns are dropped). With the local map of the scan matches and the wall
// model (2026-12-23): 6638 and 23, against 6744 and 40 (heading) and 6633
// and 29 (x and y: the cells no longer tell the two apart, the
// disagreements still do).
TEST_F(LinesCliTest, MinesScanMatchesAgreeWithTheOdometry) {
  SPLAM_SHARED_LOG_OR_SKIP(log, "breezyslam_mines/exp1.dat");
  const std::string common = "lines --input " + log + " --out ";
  Result r = RunSplam(common + (dir_ / "on").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string on = Slurp(dir_ / "on" / "summary.json");
  // 24 with the local map of 10 scans (its matches are surer, so the gate
  // is stricter), 14 against the previous scan alone.
  EXPECT_LT(JsonNumber(on, "scan_match_disagrees_with_odometry"), 30) << on;
  EXPECT_GT(JsonNumber(on, "scan_match_fused"), 165) << on;
  r = RunSplam(common + (dir_ / "flat").string() +
               " --odometry_noise_turn_fraction 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string flat = Slurp(dir_ / "flat" / "summary.json");
  EXPECT_LT(JsonNumber(on, "cloud_cells"), JsonNumber(flat, "cloud_cells"))
      << on << flat;
  r = RunSplam(common + (dir_ / "no_scrub").string() +
               " --odometry_noise_turn_m_per_rad 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string no_scrub = Slurp(dir_ / "no_scrub" / "summary.json");
  EXPECT_LT(JsonNumber(on, "scan_match_disagrees_with_odometry"),
            JsonNumber(no_scrub, "scan_match_disagrees_with_odometry"))
      << on << no_scrub;
  EXPECT_LT(JsonNumber(on, "cloud_cells"),
            JsonNumber(on, "cloud_cells_odometry"))
      << on;
  // The odometry turns too little: scan matching measures a gain of 1.074
  // (exp2: 1.076), and with it both the odometry's own map and the estimate
  // are sharper than with the nominal gain (measured 7452 against 8422
  // odometry cells, 6603 against 6798 estimate cells; 6638 against 6756
  // with the wall model).
  EXPECT_NE(on.find("\"odometry_turn_gain_mode\": \"auto\""), std::string::npos)
      << on;
  EXPECT_GT(JsonNumber(on, "odometry_turn_gain"), 1.04) << on;
  EXPECT_LT(JsonNumber(on, "odometry_turn_gain"), 1.11) << on;
  EXPECT_GT(JsonNumber(on, "odometry_turn_gain_pairs"), 50) << on;
  // The estimate: one TUM row per used scan, at increasing log times.
  const std::vector<double> times = TumTimes(dir_ / "on" / "trajectory.tum");
  EXPECT_EQ(times.size(), JsonNumber(on, "scans")) << on;
  for (size_t k = 1; k < times.size(); ++k) {
    EXPECT_GT(times[k], times[k - 1]) << k;
  }
  r = RunSplam(common + (dir_ / "nominal").string() +
               " --odometry_turn_gain 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string nominal = Slurp(dir_ / "nominal" / "summary.json");
  EXPECT_NE(nominal.find("\"odometry_turn_gain_mode\": \"fixed\""),
            std::string::npos)
      << nominal;
  EXPECT_EQ(JsonNumber(nominal, "odometry_turn_gain"), 1.0) << nominal;
  EXPECT_LT(JsonNumber(on, "cloud_cells_odometry"),
            0.95 * JsonNumber(nominal, "cloud_cells_odometry"))
      << on << nominal;
  EXPECT_LT(JsonNumber(on, "cloud_cells"), JsonNumber(nominal, "cloud_cells"))
      << on << nominal;
}

// Mines exp1's lower-left wall (a cluttered room, URG-04LX): with the range
// noise alone the wall was mapped as a fan of features a few degrees apart
// (3 crossings, the line observations' chi2 at the estimate 2.1 / 26.7 at
// the median / 90th percentile against chi2(2)'s 1.39 / 4.61, measured).
// The wall model (--wall_sigma 0.02, the default on real logs) calibrates
// them (1.15 / 5.3) and leaves one crossing.
TEST_F(LinesCliTest, MinesWallModelCalibratesTheLinesAndUnfansTheWall) {
  SPLAM_SHARED_LOG_OR_SKIP(log, "breezyslam_mines/exp1.dat");
  const std::string common = "lines --input " + log + " --out ";
  Result r = RunSplam(common + (dir_ / "on").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string on = Slurp(dir_ / "on" / "summary.json");
  r = RunSplam(common + (dir_ / "off").string() + " --wall_sigma 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string off = Slurp(dir_ / "off" / "summary.json");
  EXPECT_EQ(JsonNumber(on, "wall_sigma_m"), 0.02) << on;
  EXPECT_EQ(JsonNumber(off, "wall_sigma_m"), 0.0) << off;
  // Measured 1 and 3: the bound on the model's side is exact on purpose (a
  // second crossing is the fan coming back), the other side has a margin.
  EXPECT_LE(JsonNumber(on, "segment_crossings"), 1) << on;
  EXPECT_GE(JsonNumber(off, "segment_crossings"), 2) << off;
  EXPECT_LT(JsonNumber(on, "line_chi2_p90"), 10.0) << on;
  EXPECT_GT(JsonNumber(off, "line_chi2_p90"), 15.0) << off;
  EXPECT_GT(JsonNumber(on, "line_chi2_median"), 0.5) << on;
  EXPECT_LT(JsonNumber(on, "line_chi2_median"), 2.0) << on;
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
  // Each value of `flag` is refused with exit code 2 and `message`.
  const auto refused = [this](const std::string& flag,
                              std::initializer_list<const char*> values,
                              const std::string& message) {
    for (const char* bad : values) {
      const Result rb = RunSplam("lines --world office --" + flag + " " + bad +
                                 " --out " + dir_.string());
      EXPECT_EQ(rb.exit_code, 2) << flag << " " << bad;
      EXPECT_NE(rb.output.find(message), std::string::npos) << rb.output;
    }
  };
  refused("segment_max_offset", {"0", "-1", "nan"},
          "--segment_max_offset must be > 0");
  refused("wall_sigma", {"-0.5", "nan", "inf"},
          "--wall_sigma must be -1 (the default) or a finite value >= 0");
  refused("loop_max_correction", {"0", "-1", "nan"},
          "--loop_max_correction (inf: no bound): loop closure: max "
          "correction must be > 0");
  r = RunSplam("lines --world office --wide_loop_search maybe --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--wide_loop_search must be on or off"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --scan_match_submap 101 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--scan_match_submap must be"), std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --odometry_turn_gain 3 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--odometry_turn_gain must be auto or a number"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --loop_submap_half_window -3 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--loop_submap_half_window must be in [0, 100]"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --scan_match_slide_sigma -0.5 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--scan_match_slide_sigma must be -1 (default)"),
            std::string::npos)
      << r.output;
  r = RunSplam(
      "lines --world office --odometry_noise_turn_m_per_rad -2 --out " +
      dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--odometry_noise_turn_m_per_rad must be >= 0"),
            std::string::npos)
      << r.output;
  r = RunSplam("lines --world office --odometry_noise_turn_fraction -2 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--odometry_noise_turn_fraction must be >= 0"),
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
