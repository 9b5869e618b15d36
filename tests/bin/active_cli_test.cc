// `splam active` end to end: outputs, summary keys, flag errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "cli_test_util.h"
#include "factors/chi_square.h"

namespace {

using splam::cli_test::Result;
using splam::cli_test::Slurp;

Result RunActive(const std::string& args) {
  return splam::cli_test::Run("active " + args);
}

class ActiveCliTest : public splam::cli_test::ScratchDirTest {};

TEST_F(ActiveCliTest, AttractorPresetWritesSummaryCsvAndPictures) {
  const Result r = RunActive(
      "--world points --preset ch4-attractor "
      "--planner mpc+attractor --horizon 3 --options 5 "
      "--trials 2 --steps 200 --seed 2 --well_defined 0.015 "
      "--poorly_defined 0.25 --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  for (const char* key :
       {"\"coverage_pct\"", "\"steps_to_full_coverage\"", "\"trace_per_row\"",
        "\"ms_per_plan\"", "\"infeasible_stops\"",
        "\"planner\": \"mpc+attractor\"", "\"rigid_rotation_sigma_deg\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
  }
  // The EKF keeps the thesis' rule: no hysteresis.
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "localise_release"), 1.0) << json;
  // The thresholds in force are echoed.
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "well_defined"), 0.015) << json;
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "poorly_defined"), 0.25) << json;
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "localise_threshold"), 0.1);
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "map_threshold"), 0.2);
  // The final squared error against the truth, beside the trace.
  EXPECT_GT(splam::cli_test::JsonNumber(json, "final_sq_error_per_row"), 0.0)
      << json;
  EXPECT_NE(Slurp(dir_ / "table.md").find("| final error^2/rows |"),
            std::string::npos);
  // The start's three bearings (1 deg each) fix the rotation to 1/sqrt(3)
  // deg at first; later looks narrow it (5 % allowed: the bearing sigma is
  // re-taken at the moved means).
  EXPECT_NEAR(splam::cli_test::JsonNumber(json, "start_rotation_sigma0_deg"),
              1.0 / std::sqrt(3.0), 1e-6)
      << json;
  const double end =
      splam::cli_test::JsonNumber(json, "start_rotation_sigma_deg");
  EXPECT_GT(end, 0.0) << json;
  EXPECT_LE(end, 1.05 / std::sqrt(3.0)) << json;
  EXPECT_LT(splam::cli_test::JsonNumber(json, "start_rotation_trace_per_row"),
            splam::cli_test::JsonNumber(json, "trace_per_row"))
      << json;
  const double given =
      splam::cli_test::JsonNumber(json, "start_conditional_trace_per_row");
  EXPECT_GT(given, 0.0) << json;
  EXPECT_LT(given, splam::cli_test::JsonNumber(json, "trace_per_row")) << json;
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "start_conditional_trials"), 2)
      << json;
  // The least-squares rigid fit takes most of a 200-step map's trace (it
  // also absorbs common drift, so it is not what the start alone fixes).
  const double rigid = splam::cli_test::JsonNumber(json, "rigid_fraction");
  EXPECT_GT(rigid, 0.3) << json;
  EXPECT_LE(rigid, 1.0) << json;
  EXPECT_GT(splam::cli_test::JsonNumber(json, "rigid_rotation_sigma_deg"), 0.0);
  // The final NEES of both trials, per dof, with its chi2 95 % band; the
  // table gives it per trial.
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "final_nees_trials"), 2) << json;
  // dof: the pose and 2 per feature, in each trial (features_found is the
  // mean over the two).
  const double dof = splam::cli_test::JsonNumber(json, "final_nees_dof");
  EXPECT_EQ(dof,
            2 * 3 + 4 * splam::cli_test::JsonNumber(json, "features_found"))
      << json;
  // The band is chi2(0.025 / 0.975, dof) / dof.
  const double lo = splam::cli_test::JsonNumber(json, "final_nees_per_dof_lo");
  const double hi = splam::cli_test::JsonNumber(json, "final_nees_per_dof_hi");
  EXPECT_NEAR(lo, splam::ChiSquareQuantile(0.025, dof) / dof, 1e-12) << json;
  EXPECT_NEAR(hi, splam::ChiSquareQuantile(0.975, dof) / dof, 1e-12) << json;
  const double ratio = splam::cli_test::JsonNumber(json, "final_nees_per_dof");
  EXPECT_GT(ratio, 0.3) << json;
  EXPECT_LT(ratio, 3.0) << json;
  EXPECT_NE(Slurp(dir_ / "table.md").find("final NEES / dof"),
            std::string::npos);
  for (const char* f :
       {"trial_0.csv", "trial_1.csv", "trial_0.svg", "trial_0_modes.txt",
        "coverage.svg", "trace.svg", "table.md"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / f)) << f;
  }
  const std::string csv = Slurp(dir_ / "trial_0.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 201);  // header + T
  EXPECT_NE(csv.find(",explore,"), std::string::npos);
  EXPECT_NE(csv.find("attractor_x,attractor_y,reference_x,reference_y,"),
            std::string::npos);
  EXPECT_NE(Slurp(dir_ / "table.md").find("1606"), std::string::npos);
  EXPECT_NE(Slurp(dir_ / "trial_0.svg").find("<svg"), std::string::npos);
  EXPECT_NE(Slurp(dir_ / "trace.svg").find("thesis Table 4-2 mean"),
            std::string::npos);
}

TEST_F(ActiveCliTest, NoisePresetWithBaselines) {
  for (const char* planner : {"random", "fixed"}) {
    const Result r =
        RunActive(std::string("--preset ch4-noise --planner ") + planner +
                  " --trials 1 --steps 50 "
                  "--noise_level 3 --out " +
                  dir_.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(Slurp(dir_ / "summary.json").find("\"sigma_v_mps\": 0.06"),
              std::string::npos);
  }
}

// --sensor_range / --fov_half_deg replace the preset's limits, in the
// robot's sensor and in the world's placement of the start features.
TEST_F(ActiveCliTest, SensorFlagsReplaceThePresetsLimits) {
  // One trial of one step; the summary it writes ("" if it failed).
  auto summary = [&](const std::string& args) {
    const Result r =
        RunActive(args + " --trials 1 --steps 1 --out " + dir_.string());
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.output;
    return r.exit_code == 0 ? Slurp(dir_ / "summary.json") : std::string();
  };
  // ch4-noise sees every feature from the start; with 4.4.3's +-pi/8 it
  // cannot (20 features in the box, a few in a 45 deg wedge of 12 m).
  std::string json = summary(
      "--preset ch4-noise --planner fixed --sensor_range 12 "
      "--fov_half_deg 22.5");
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "sensor_range_m"), 12.0);
  EXPECT_NEAR(splam::cli_test::JsonNumber(json, "fov_half_deg"), 22.5, 1e-12);
  EXPECT_LT(splam::cli_test::JsonNumber(json, "features_found"), 10.0) << json;
  EXPECT_NE(Slurp(dir_ / "table.md")
                .find("range 12.00 m, field of view +-22.5 deg "
                      "(--sensor_range / --fov_half_deg)"),
            std::string::npos);
  // No range limit is written as null.
  json = summary("--preset ch4-attractor --planner mpc --sensor_range inf");
  EXPECT_NE(json.find("\"sensor_range_m\": null"), std::string::npos) << json;
  EXPECT_NEAR(splam::cli_test::JsonNumber(json, "fov_half_deg"), 45.0, 1e-12);
  // ch4-attractor places 3 features in view of the start: in view of the
  // narrower sensor given here (a world placed for 5 m / 45 deg would have
  // all 3 inside 3 m / 30 deg about 1 % of the time), so the first look
  // still fixes the rotation to 1 / sqrt(3) deg.
  json = summary(
      "--preset ch4-attractor --planner mpc --seed 4 --sensor_range 3 "
      "--fov_half_deg 30");
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "sensor_range_m"), 3.0);
  EXPECT_NEAR(splam::cli_test::JsonNumber(json, "fov_half_deg"), 30.0, 1e-12);
  EXPECT_NEAR(splam::cli_test::JsonNumber(json, "start_rotation_sigma0_deg"),
              1.0 / std::sqrt(3.0), 1e-6)
      << json;
}

TEST_F(ActiveCliTest, SmootherEstimatorRunsTheLoop) {
  const Result r = RunActive(
      "--preset ch4-attractor --planner mpc+attractor --estimator smoother "
      "--marg lag:30 --trials 1 --steps 120 --seed 3 --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  // The smoother's default release is 0.5 (README: its trials otherwise
  // cycle between the improve modes).
  EXPECT_EQ(splam::cli_test::JsonNumber(json, "localise_release"), 0.5) << json;
  for (const char* key : {"\"estimator\": \"smoother\"",
                          "\"marginalisation\": \"lag:30\"", "\"pose_nees\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
  }
  const std::string csv = Slurp(dir_ / "trial_0.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 121);
  EXPECT_NE(csv.find("pose_nees"), std::string::npos);
}

TEST_F(ActiveCliTest, BadFlagsAreClearErrors) {
  const std::string out = " --out " + dir_.string();
  const std::string att = "active --preset ch4-attractor ";
  // Each: the arguments, and what the error must say ("" = only exit 2).
  const std::pair<std::string, std::string> cases[] = {
      {"active --preset ch9" + out, "unknown preset 'ch9'"},
      {att + "--planner magic" + out,
       "known: fixed, mpc, mpc+attractor, random"},
      {att + "--estimator ukf" + out, "ekf, smoother"},
      {att + "--marg lag:10" + out, "--estimator smoother only"},  // EKF
      {att + "--estimator smoother --marg lag:x" + out, "--marg"},
      {att + "--estimator smoother --drift_tolerance -1" + out,
       "drift_tolerance must be >= 0"},
      {att + "--horizon 0" + out, ""},
      // Within each flag's range, but a tree that cannot be stored.
      {att + "--horizon 5 --options 64" + out,
       "--horizon/--options/--threads: the search is too large"},
      {att + "--attractor_placement sideways" + out, "reachable or line"},
      {att + "--explored_margin_sigma -1" + out,
       "margin (sigma) must be finite and >= 0"},
      {att + "--anchor_steps -5" + out, "anchor steps must be >= 0"},
      {att + "--localise_threshold 0" + out,
       "thresholds must be finite and > 0"},
      {att + "--localise_release 1.5" + out,
       "localise_release must be in (0, 1]"},
      {att + "--well_defined nan" + out, "thresholds must be finite and > 0"},
      {att + "--well_defined 0.3" + out,
       "well-defined threshold must be below the poorly-defined one"},
      {att + "--noise_level 2" + out, ""},
      {att + "--sensor_range 0" + out, "--sensor_range must be > 0.05 m"},
      {att + "--sensor_range nan" + out, "--sensor_range must be"},
      {att + "--fov_half_deg 0" + out, "--fov_half_deg must be in (0, 180]"},
      {att + "--fov_half_deg 200" + out, "--fov_half_deg must be in (0, 180]"},
      {att + "--world lines" + out, ""},
      {att, ""},  // no --out
  };
  for (const auto& [args, message] : cases) {
    splam::cli_test::ExpectRefused(args, message);
  }
}

}  // namespace
