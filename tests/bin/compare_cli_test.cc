// End-to-end tests of `splam compare`: the outputs and summary keys on a
// small seeded preset, the thesis-lines preset, a Victoria Park prefix
// against the batch optimum, and flag errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_test_util.h"

namespace splam {
namespace {

using cli_test::JsonNumber;
using cli_test::Result;
using cli_test::Slurp;
const auto RunSplam = cli_test::Run;

class CompareCliTest : public cli_test::ScratchDirTest {};

TEST_F(CompareCliTest, PointsPresetWritesEveryOutput) {
  const Result r = RunSplam(
      "compare --preset points --runs 3 --seed 2 "
      "--compare_steps 300 --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"ekf.csv", "smoother.csv", "smoother_marg.csv",
                        "nees.svg", "time.svg", "map.svg", "summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / f)) << f;
  }
  const std::string json = Slurp(dir_ / "summary.json");
  const double low = JsonNumber(json, "anees_low");
  const double high = JsonNumber(json, "anees_high");
  EXPECT_LT(low, high);
  for (const char* e : {"ekf", "smoother", "smoother_marg"}) {
    const std::string name(e);
    const double anees = JsonNumber(json, name + "_anees");
    EXPECT_TRUE(std::isfinite(anees)) << name;
    // Short runs with known association: every estimator is consistent.
    EXPECT_GT(anees, low) << name;
    EXPECT_LT(anees, high) << name;
    const double rmse = JsonNumber(json, name + "_rmse_m");
    EXPECT_GT(rmse, 0.0) << name;
    EXPECT_LT(rmse, 0.5) << name;
    EXPECT_GT(JsonNumber(json, name + "_ms_per_step"), 0.0) << name;
    // Measured per estimator (Linux); a few MB at most on this short run.
    const double memory = JsonNumber(json, name + "_peak_memory_mb");
    EXPECT_GE(memory, 0.0) << name;
    EXPECT_LT(memory, JsonNumber(json, "peak_rss_mb")) << name;
  }
  // 61 steps (a pose every 5 controls, plus the start) + header.
  const std::string csv = Slurp(dir_ / "ekf.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 62);
}

// "+landmarks": landmarks leave the state with the poses and start afresh when
// seen again; the summary counts both, and the estimator stays consistent.
TEST_F(CompareCliTest, MarginalisingLandmarksIsCountedAndConsistent) {
  const Result r = RunSplam(
      "compare --preset points --runs 3 --seed 2 --compare_steps 600 "
      "--estimators smoother_marg --marg lag:10+landmarks --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("started afresh"), std::string::npos) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  EXPECT_GT(JsonNumber(json, "smoother_marg_restarted_landmarks"), 0.0) << json;
  EXPECT_GT(JsonNumber(json, "smoother_marg_marginalised_landmarks"), 0.0)
      << json;
  const double anees = JsonNumber(json, "smoother_marg_anees");
  EXPECT_GT(anees, JsonNumber(json, "anees_low")) << json;
  EXPECT_LT(anees, JsonNumber(json, "anees_high")) << json;
}

// --association nn applies to every estimator: the smoothers associate
// against their own map with their marginal covariance and report what they
// did; on this short, well-separated world they stay consistent.
TEST_F(CompareCliTest, NearestNeighbourAssociationForEveryEstimator) {
  const Result r = RunSplam(
      "compare --preset points --runs 3 --seed 2 --compare_steps 300 "
      "--association nn --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("smoother: nearest-neighbour association of"),
            std::string::npos)
      << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  for (const char* e : {"smoother", "smoother_marg"}) {
    const std::string name(e);
    EXPECT_GT(JsonNumber(json, name + "_associated"), 0.0) << json;
    EXPECT_GT(JsonNumber(json, name + "_new_landmarks"), 0.0) << json;
    EXPECT_EQ(JsonNumber(json, name + "_dropped_observations"), 0.0) << json;
  }
  for (const char* e : {"ekf", "smoother", "smoother_marg"}) {
    const std::string name(e);
    const double anees = JsonNumber(json, name + "_anees");
    EXPECT_GT(anees, JsonNumber(json, "anees_low")) << name;
    EXPECT_LT(anees, JsonNumber(json, "anees_high")) << name;
  }
}

TEST_F(CompareCliTest, ThesisLinesPresetRuns) {
  const Result r =
      RunSplam("compare --preset thesis-lines --runs 2 --out " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "ekf_anees")));
  EXPECT_TRUE(std::isfinite(JsonNumber(json, "smoother_anees")));
  EXPECT_EQ(JsonNumber(json, "steps"), 21);
}

// --pose_every N adds pure-odometry poses between the laser updates (Fig
// 5-5's every-step view); the update-step ANEES (Fig 5-6) is reported apart.
TEST_F(CompareCliTest, ThesisLinesPoseEveryReportsUpdateSteps) {
  const Result r = RunSplam(
      "compare --preset thesis-lines --runs 2 --pose_every 10 --compare_steps "
      "200 --estimators ekf,smoother --out " +
      dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  EXPECT_EQ(JsonNumber(json, "steps"), 21);  // 200 steps, a pose every 10
  for (const char* e : {"ekf", "smoother"}) {
    const double all = JsonNumber(json, std::string(e) + "_anees");
    const double updates = JsonNumber(json, std::string(e) + "_anees_updates");
    EXPECT_TRUE(std::isfinite(all)) << json;
    EXPECT_TRUE(std::isfinite(updates)) << json;
    EXPECT_NE(all, updates) << json;  // 5 of 21 poses are updates
  }
  EXPECT_NE(r.output.find("ANEES at the update steps only"), std::string::npos);
}

TEST_F(CompareCliTest, FileInputUsesTheBatchOptimum) {
  // The first 300 poses of Victoria Park (odometry + landmarks).
  std::ifstream in(std::string(SPLAM_SOURCE_DIR) +
                   "/datasets/victoria_park/victoria_park.txt");
  ASSERT_TRUE(in.good());
  std::filesystem::create_directories(dir_);
  std::ofstream out(dir_ / "vp300.txt");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string tag;
    long a = 0, b = 0;
    ss >> tag >> a >> b;
    if (tag == "ODOMETRY" && b >= 300) break;
    out << line << "\n";
  }
  out.close();
  const Result r = RunSplam("compare --input " + (dir_ / "vp300.txt").string() +
                            " --out " + (dir_ / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "out" / "summary.json");
  EXPECT_NE(json.find("\"reference\": \"batch optimum\""), std::string::npos)
      << json;
  EXPECT_TRUE(std::isnan(JsonNumber(json, "ekf_anees")));  // no truth
  EXPECT_GE(JsonNumber(json, "ekf_rmse_m"), 0.0);
  EXPECT_GE(JsonNumber(json, "smoother_rmse_m"), 0.0);
}

TEST_F(CompareCliTest, BadFlagsAreClearErrors) {
  Result r =
      RunSplam("compare --preset points --out " + dir_.string() + " --input x");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("exactly one of --preset and --input"),
            std::string::npos);
  r = RunSplam("compare --preset nope --out " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown --preset 'nope'"), std::string::npos);
  r = RunSplam("compare --preset points --estimators ekf,foo --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--estimators"), std::string::npos);
  r = RunSplam("compare --input /nonexistent/file.txt --out " + dir_.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/file.txt"), std::string::npos);
  r = RunSplam("compare --preset points --window_poses 0 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("window_poses must be >= 1"), std::string::npos)
      << r.output;
  // Victoria Park has no ground truth: the reference needs the full smoother,
  // refused before anything runs.
  r = RunSplam(
      "compare --input " + std::string(SPLAM_SOURCE_DIR) +
      "/datasets/victoria_park/victoria_park.txt --estimators ekf --out " +
      dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("add smoother to --estimators"), std::string::npos)
      << r.output;
  r = RunSplam("compare --preset points --pose_every 2 --out " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--pose_every applies to --preset thesis-lines"),
            std::string::npos)
      << r.output;
  r = RunSplam("compare --preset thesis-lines --pose_every -1 --out " +
               dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--pose_every must be >= 0"), std::string::npos);
  r = RunSplam("compare --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("thesis-lines"), std::string::npos);
}

}  // namespace
}  // namespace splam
