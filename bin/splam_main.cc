// splam: command-line tools over the splam library. No algorithm lives here.
#include <glog/logging.h>

#include <cstring>
#include <iostream>
#include <string>

#include "bin/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"solve", splam::SolveCommand,
     "estimate a trajectory and map from a g2o / TORO / Victoria Park file"},
    {"consistency", splam::ConsistencyCommand,
     "Monte Carlo NEES of smoothing with each marginalisation policy"},
    {"targets", splam::TargetsCommand,
     "plan robot paths that localise bearing-only targets (thesis ch. 3)"},
    {"compare", splam::CompareCommand,
     "EKF-SLAM vs full and marginalised smoothing: NEES, RMSE, time"},
    {"active", splam::ActiveCommand,
     "active SLAM with point features: MPC + attractor (thesis ch. 4)"},
    {"lines", splam::LinesCommand,
     "laser line-feature SLAM on a simulated world or a laser log"},
};

void PrintUsage(std::ostream& os) {
  os << "splam - Simultaneous Planning, Localisation And Mapping\n\n"
        "usage: splam <command> [flags]     (splam <command> --help for its "
        "flags)\n\ncommands:\n";
  for (const Command& c : kCommands) {
    os << "  " << c.name << std::string(13 - std::strlen(c.name), ' ')
       << c.summary << "\n";
  }
  os << "\nexample:\n  splam solve --input datasets/victoria_park/"
        "victoria_park.txt --mode incremental --out out/victoria_park\n";
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog; without this each run that logs starts with
  // "WARNING: Logging before InitGoogleLogging() is written to STDERR".
  // To stderr only, as before it: no log files under /tmp.
  FLAGS_logtostderr = true;
  google::InitGoogleLogging("splam");
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 ||
      std::strcmp(argv[1], "-h") == 0 || std::strcmp(argv[1], "help") == 0) {
    PrintUsage(std::cout);
    return argc < 2 ? 2 : 0;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) == 0) return c.run(argc - 1, argv + 1);
  }
  std::cerr << "splam: unknown command '" << argv[1] << "'\n\n";
  PrintUsage(std::cerr);
  return 2;
}
