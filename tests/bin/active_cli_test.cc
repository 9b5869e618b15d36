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

#include "cli_test_util.h"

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
  // The least-squares rigid fit takes most of a 200-step map's trace (it
  // also absorbs common drift, so it is not what the start alone fixes).
  const double rigid = splam::cli_test::JsonNumber(json, "rigid_fraction");
  EXPECT_GT(rigid, 0.3) << json;
  EXPECT_LE(rigid, 1.0) << json;
  EXPECT_GT(splam::cli_test::JsonNumber(json, "rigid_rotation_sigma_deg"), 0.0);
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
  Result r = RunActive("--preset ch9" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown preset 'ch9'"), std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --planner magic" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("known: fixed, mpc, mpc+attractor, random"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --estimator ukf" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("ekf, smoother"), std::string::npos) << r.output;
  r = RunActive("--preset ch4-attractor --marg lag:10" + out);  // EKF
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--estimator smoother only"), std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --estimator smoother --marg lag:x" +
                out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--marg"), std::string::npos) << r.output;
  r = RunActive(
      "--preset ch4-attractor --estimator smoother "
      "--drift_tolerance -1" +
      out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("drift_tolerance must be >= 0"), std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --horizon 0" + out);
  EXPECT_EQ(r.exit_code, 2);
  r = RunActive("--preset ch4-attractor --attractor_placement sideways" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("reachable or line"), std::string::npos) << r.output;
  r = RunActive("--preset ch4-attractor --explored_margin_sigma -1" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("margin (sigma) must be finite and >= 0"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --anchor_steps -5" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("anchor steps must be >= 0"), std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --localise_threshold 0" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("thresholds must be finite and > 0"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --localise_release 1.5" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("localise_release must be in (0, 1]"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --well_defined nan" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("thresholds must be finite and > 0"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --well_defined 0.3" + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("well-defined threshold must be below the "
                          "poorly-defined one"),
            std::string::npos)
      << r.output;
  r = RunActive("--preset ch4-attractor --noise_level 2" + out);
  EXPECT_EQ(r.exit_code, 2);
  r = RunActive("--preset ch4-attractor --world lines" + out);
  EXPECT_EQ(r.exit_code, 2);
  r = RunActive("--preset ch4-attractor");
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
