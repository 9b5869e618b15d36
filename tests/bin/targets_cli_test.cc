// `splam targets` end to end: outputs, summary keys, flag errors.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_test_util.h"

namespace {

using splam::cli_test::Result;
using splam::cli_test::Slurp;

Result RunTargets(const std::string& args) {
  return splam::cli_test::Run("targets " + args);
}

class TargetsCliTest : public splam::cli_test::ScratchDirTest {};

TEST_F(TargetsCliTest, WritesSummaryTableAndPictures) {
  const Result r =
      RunTargets("--out " + dir_.string() +
                 " --planner eets,decentralised --compare eets+refine "
                 "--trials 2 --steps 8 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir_ / "summary.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string json = ss.str();
  for (const char* key :
       {"\"mean_info\"", "\"mean_ms_per_plan\"",
        "\"mean_predictions_per_plan\"", "\"nogo_violations\"",
        "\"mean_info_decentralised\"", "\"plan_value_ratio_eets_refine\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_NE(r.output.find("ratio to eets"), std::string::npos) << r.output;
  for (const char* f :
       {"table.txt", "info.svg", "trial_0.svg", "trial_1.svg"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / f)) << f;
  }
}

TEST_F(TargetsCliTest, UavScenarioRunsEndToEnd) {
  const Result r = RunTargets(
      "--out " + dir_.string() +
      " --scenario uav --planner eets,eets+refine,decentralised,fixed "
      "--horizon 2 --trials 1 --steps 6 --seed 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string json = Slurp(dir_ / "summary.json");
  for (const char* key :
       {"\"scenario\": \"uav\"", "\"targets\": 3", "\"mean_info\"",
        "\"mean_ms_per_plan\"", "\"mean_predictions_per_plan\"",
        "\"nogo_violations\"", "\"mean_info_eets_refine\"",
        "\"mean_info_fixed\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_NE(r.output.find("2 UAVs, 3 targets"), std::string::npos) << r.output;
  const std::string svg = Slurp(dir_ / "trial_0.svg");
  EXPECT_NE(svg.find("2 UAVs, 3 targets"), std::string::npos);
  EXPECT_NE(svg.find("no-go zone: first plan"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "info.svg"));
  const Result bad =
      RunTargets("--out " + dir_.string() + " --scenario 3d --trials 1");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("expected 2d or uav"), std::string::npos)
      << bad.output;
}

TEST_F(TargetsCliTest, BadFlagsAreClearErrors) {
  Result r = RunTargets("--out " + dir_.string() + " --planner sqp");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown planner 'sqp'"), std::string::npos)
      << r.output;
  r = RunTargets("--out " + dir_.string() + " --planner eets:x");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("NAME:N_OPTIONS"), std::string::npos) << r.output;
  r = RunTargets("--out " + dir_.string() + " --horizon 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("horizon"), std::string::npos) << r.output;
  r = RunTargets("--trials 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--out is required"), std::string::npos) << r.output;
}

// Flag values inside each flag's range that together ask for the impossible:
// a clear error at once, not an allocation failure, nor a run that never ends.
TEST_F(TargetsCliTest, SearchesAndWorldsThatCannotBeMadeAreClearErrors) {
  const std::string one = "--out " + dir_.string() + " --steps 1 --trials 1 ";
  // Each robot's tree: 1024^4 nodes.
  Result r = RunTargets(one + "--horizon 4 --options 1024");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--planner eets with --horizon 4: robot 0: the "
                          "search is too large"),
            std::string::npos)
      << r.output;
  // The joint tree: 3^100 controls per step, then (3^2)^12 leaves.
  for (const std::string flags :
       {"--robots 100", "--robots 2 --horizon 12 --options 3"}) {
    r = RunTargets(one + flags);
    EXPECT_EQ(r.exit_code, 1) << flags << "\n" << r.output;
    EXPECT_NE(
        r.output.find("eets trial 0: step 0: eets: the search is too large"),
        std::string::npos)
        << flags << "\n"
        << r.output;
  }
  // 16 targets 6 m apart do not fit in the central 15 m x 15 m.
  r = RunTargets(one + "--targets 16");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("no room for 16 targets 6 m apart"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "summary.json"));
}

}  // namespace
