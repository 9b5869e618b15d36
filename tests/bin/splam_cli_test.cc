// End-to-end tests of the `splam` binary: flags, outputs, errors, exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_test_util.h"
#include "datasets/g2o_reader.h"

namespace splam {
namespace {

using cli_test::Result;
using cli_test::Slurp;
const auto RunSplam = cli_test::Run;

class SplamCliTest : public cli_test::ScratchDirTest {};

// A square driven twice with a loop closure, odometry slightly wrong.
const char kSquare[] =
    "EDGE_SE2 0 1 1.02 0 1.5708 100 0 0 100 0 400\n"
    "EDGE_SE2 1 2 0.98 0.01 1.58 100 0 0 100 0 400\n"
    "EDGE_SE2 2 3 1.01 0 1.56 100 0 0 100 0 400\n"
    "EDGE_SE2 3 4 1.0 -0.02 1.575 100 0 0 100 0 400\n"
    "EDGE_SE2 0 4 0 0 0 100 0 0 100 0 400\n"
    "EDGE_SE2 4 5 1.0 0 1.5708 100 0 0 100 0 400\n"
    "EDGE_SE2 1 5 0 0 0 100 0 0 100 0 400\n";

TEST_F(SplamCliTest, HelpExplainsTheCommands) {
  Result r = RunSplam("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("solve"), std::string::npos) << r.output;
  r = RunSplam("solve --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--input FILE"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("summary.json"), std::string::npos) << r.output;
  r = RunSplam("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown command"), std::string::npos) << r.output;
}

TEST_F(SplamCliTest, SolveWritesEstimateTrajectoryPictureAndSummary) {
  const std::string input = Write("square.g2o", kSquare);
  for (const std::string mode : {"batch", "incremental"}) {
    const std::filesystem::path out = dir_ / mode;
    Result r = RunSplam("solve --input " + input + " --mode " + mode +
                        " --out " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string summary = Slurp(out / "summary.json");
    for (const char* key :
         {"\"poses\": 6", "\"landmarks\": 0", "\"factors\": 7",
          "\"initial_cost\"", "\"final_cost\"", "\"iterations\"", "\"seconds\"",
          "\"max_step_ms\"", "\"converged\": true"}) {
      EXPECT_NE(summary.find(key), std::string::npos) << key << " in\n"
                                                      << summary;
    }
    // The estimate is a g2o file splam reads back, with the input's edges.
    Graph g;
    Status s = ReadG2o((out / "estimate.g2o").string(), &g);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(g.poses.size(), 6u);
    EXPECT_EQ(g.edges.size(), 7u);
    EXPECT_TRUE(g.poses[0].has_initial);
    // TUM: one line per pose, 8 numbers each.
    std::istringstream tum(Slurp(out / "trajectory.tum"));
    std::string line;
    int lines = 0;
    while (std::getline(tum, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      double v;
      int count = 0;
      while (fields >> v) ++count;
      EXPECT_EQ(count, 8) << line;
      ++lines;
    }
    EXPECT_EQ(lines, 6);
    const std::string svg = Slurp(out / "map.svg");
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("<polyline"), std::string::npos);
  }
}

TEST_F(SplamCliTest, BadInputIsAClearErrorWithFileAndLine) {
  const std::string input = Write(
      "bad.g2o", std::string(kSquare) + "EDGE_SE2 5 6 1 0 0 nan 0 0 1 0 1\n");
  Result r =
      RunSplam("solve --input " + input + " --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad.g2o:8"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "o" / "summary.json"));

  r = RunSplam("solve --input " + (dir_ / "missing.g2o").string() + " --out " +
               (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("missing.g2o"), std::string::npos) << r.output;

  r = RunSplam("solve --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--input is required"), std::string::npos)
      << r.output;
  r = RunSplam("solve --input " + input + " --out " + (dir_ / "o").string() +
               " --mode sideways");
  EXPECT_EQ(r.exit_code, 2);
  r = RunSplam("solve --input " + input + " --out " + (dir_ / "o").string() +
               " --window 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("bad flags: --window must be >= 1"),
            std::string::npos)
      << r.output;
}

// What gflags would refuse itself (and exit 1 on) is refused like any other
// bad flag, with exit status 2 and the flag named, by every command.
TEST_F(SplamCliTest, FlagSyntaxErrorsExit2AndNameTheFlag) {
  const std::string out = " --out " + (dir_ / "o").string();
  for (const char* command :
       {"solve", "consistency", "targets", "compare", "active", "lines"}) {
    cli_test::ExpectRefused(std::string(command) + out + " --bogus 1",
                            "unknown flag --bogus (see --help)");
  }
  const std::pair<std::string, std::string> cases[] = {
      {"solve --input x" + out + " --progress false",
       "--progress false: a boolean flag takes its value after '=' "
       "(--progress=false)"},
      {"solve --input x" + out + " --progress=maybe",
       "--progress=maybe: expected true or false"},
      {"solve --input x" + out + " --window nan",
       "--window nan: expected a 32-bit integer"},
      {"solve --input x" + out + " --window 99999999999",
       "--window 99999999999: expected a 32-bit integer"},
      {"targets" + out + " --horizon 3.5",
       "--horizon 3.5: expected a 32-bit integer"},
      {"active --preset ch4-attractor" + out + " --fov_half_deg abc",
       "--fov_half_deg abc: expected a number"},
      {"active --preset ch4-attractor" + out + " --trials",
       "--trials needs a value (a 32-bit integer)"},
      // Lists: an item twice, or an empty one, is a mistake to report.
      {"consistency" + out + " --policies full,full",
       "--policies full,full: 'full' is given twice"},
      {"consistency" + out + " --policies full,", "an empty item"},
      {"solve --input x" + out + " --loss odom=huber,odom=cauchy",
       "family 'odom' is given twice"},
      {"targets" + out + " --planner fixed,fixed",
       "--planner fixed,fixed: 'fixed' is given twice"},
      {"targets" + out + " --compare eets,", "--compare eets,: an empty item"},
  };
  for (const auto& [args, message] : cases) {
    cli_test::ExpectRefused(args, message);
  }
  // The forms gflags accepts still pass the check: --noNAME, NAME=VALUE,
  // dashes for underscores, decimal with a leading 0, hexadecimal, and a
  // negative number as a value; solve's own check then refuses the last.
  const Result r =
      RunSplam("solve --input " + (dir_ / "missing.g2o").string() + out +
               " --noprogress --final_solve=false --outlier-rejection none "
               "--window 08 --max_iterations 0x10 --boundary_tolerance -1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("bad flags: --boundary_tolerance must be >= 0"),
            std::string::npos)
      << r.output;
}

TEST_F(SplamCliTest, RobustLossesAndOutlierRejectionAreFlags) {
  // kSquare plus a false closure that says pose 2 is 5 m beside pose 0.
  const std::string input =
      Write("outlier.g2o",
            std::string(kSquare) + "EDGE_SE2 0 2 5 5 0 100 0 0 100 0 400\n");
  const std::string out = (dir_ / "o").string();
  Result r = RunSplam("solve --input " + input + " --out " + out +
                      " --mode batch --outlier-rejection dcs");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("loop closures 3, rejected (weight < 0.1) 1"),
            std::string::npos)
      << r.output;
  const std::string summary = Slurp(dir_ / "o" / "summary.json");
  EXPECT_NE(summary.find("\"loss_loop\": \"dcs:11.3449\""), std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"loss_odom\": \"none\""), std::string::npos)
      << summary;
  EXPECT_NE(summary.find("\"loop_closures_rejected\": 1"), std::string::npos)
      << summary;

  r = RunSplam("solve --input " + input + " --out " + out +
               " --mode batch --loss loop=cauchy:0.5,odom=huber:2");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(
      Slurp(dir_ / "o" / "summary.json").find("\"loss_loop\": \"cauchy:0.5\""),
      std::string::npos);

  r = RunSplam("solve --input " + input + " --out " + out +
               " --outlier-rejection gnc");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--outlier-rejection must be none or dcs"),
            std::string::npos)
      << r.output;
  r = RunSplam("solve --input " + input + " --out " + out +
               " --loss wheel=huber");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("unknown family 'wheel'"), std::string::npos)
      << r.output;
  r = RunSplam("solve --input " + input + " --out " + out +
               " --loss loop=huber --outlier-rejection dcs");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("give one"), std::string::npos) << r.output;
}

// No silent failure: a solve that stops before convergence says so in the
// exit status, on stderr and in summary.json (the outputs are still written).
TEST_F(SplamCliTest, ASolveThatDoesNotConvergeExitsWith3) {
  const std::string input =
      Write("hard.g2o",
            std::string(kSquare) + "EDGE_SE2 0 2 5 5 0 100 0 0 100 0 400\n");
  Result r =
      RunSplam("solve --input " + input + " --out " + (dir_ / "o").string() +
               " --mode batch --max_iterations 1");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("did not converge"), std::string::npos) << r.output;
  const std::string summary = Slurp(dir_ / "o" / "summary.json");
  EXPECT_NE(summary.find("\"converged\": false"), std::string::npos) << summary;
  EXPECT_TRUE(std::filesystem::exists(dir_ / "o" / "estimate.g2o"));
}

TEST_F(SplamCliTest, IncrementalShowsProgressOnStderr) {
  const std::string input = Write("square.g2o", kSquare);
  Result r =
      RunSplam("solve --input " + input + " --out " + (dir_ / "o").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("100%"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pose 6/6"), std::string::npos) << r.output;
}

// A tiny Monte Carlo (2 runs, 200 controls): the command writes its picture
// and a summary with the documented keys; its NEES numbers are checked for
// being finite and positive only (50-run consistency is a benchmark, see the
// README).
TEST_F(SplamCliTest, ConsistencyWritesNeesPlotAndSummary) {
  const std::filesystem::path out = dir_ / "c";
  Result r = RunSplam(
      "consistency --runs 2 --steps 200 --seed 3 --policies full,lag:10 "
      "--out " +
      out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string summary = Slurp(out / "summary.json");
  for (const char* key :
       {"\"anees_low\"", "\"anees_high\"", "\"anees_full\"", "\"inside_full\"",
        "\"anees_lag:10\"", "\"inside_lag:10\""}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key << " in\n"
                                                    << summary;
  }
  EXPECT_EQ(summary.find("null"), std::string::npos) << summary;
  EXPECT_NE(Slurp(out / "nees.svg").find("<polyline"), std::string::npos);
  r = RunSplam("consistency --policies lag:x --out " + out.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("lag:x"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace splam
