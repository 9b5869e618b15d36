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

namespace {

struct Result {
  int exit_code = -1;
  std::string output;
};

Result RunTargets(const std::string& args) {
  const std::string command =
      std::string(SPLAM_CLI) + " targets " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    r.output.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class TargetsCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("splam_targets_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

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

}  // namespace
