// Planning time per step of the point active-SLAM planners inside the closed
// loop (ch4-attractor preset): median, mean and p90 of the wall time of
// Planner::Plan per step, for D in {1, 3, 5} and N_omega = 5.
//
//   build/benchmarks/active_planning_driver [steps=1500] [seeds=3]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "planning/active_slam_loop.h"

int main(int argc, char** argv) {
  using namespace splam;
  const int steps = argc > 1 ? std::atoi(argv[1]) : 1500;
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 3;
  if (steps < 1 || seeds < 1) {
    std::fprintf(stderr,
                 "usage: active_planning_driver [steps>=1] [seeds>=1]\n");
    return 2;
  }
  ActivePreset preset;
  if (!GetActivePreset("ch4-attractor", &preset).ok()) return 1;
  std::printf("%-16s %3s %3s %10s %10s %10s %8s\n", "planner", "D", "N",
              "median_ms", "mean_ms", "p90_ms", "plans");
  for (const char* planner : {"mpc", "mpc+attractor"}) {
    for (int D : {1, 3, 5}) {
      std::vector<double> ms;
      for (int s = 1; s <= seeds; ++s) {
        ActiveWorld world;
        if (!MakeActiveWorld(preset, s, &world).ok()) return 1;
        ActiveRunOptions o;
        o.setup = preset.planner_setup;
        o.setup.slam.eets.horizon = D;
        o.planner = planner;
        o.steps = steps;
        o.seed = s;
        ActiveRunResult r;
        const Status st = RunActiveSlam(world, o, &r);
        if (!st.ok()) {
          std::fprintf(stderr, "%s\n", st.message().c_str());
          return 1;
        }
        for (const ActiveStepRecord& rec : r.records) ms.push_back(rec.plan_ms);
      }
      std::sort(ms.begin(), ms.end());
      double mean = 0;
      for (double v : ms) mean += v / ms.size();
      std::printf("%-16s %3d %3d %10.4f %10.4f %10.4f %8zu\n", planner, D,
                  preset.planner_setup.slam.num_options, ms[ms.size() / 2],
                  mean, ms[ms.size() * 9 / 10], ms.size());
    }
  }
  return 0;
}
