// Per-step latency of incremental smoothing with marginalisation on long
// simulated point-landmark runs: does the step cost stay flat as the run
// grows? Prints p50 / p99 / max step times over the whole run and over its
// last 1000 steps, for 1k, 10k and 100k steps.
//
//   build/benchmarks/latency_driver [--policy lag:50] [--window 15] [--max_steps 100000]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "datasets/point_world_simulator.h"
#include "solvers/graph_runner.h"

namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string policy = "lag:50";
  int max_steps = 100000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--policy") == 0) policy = argv[i + 1];
    if (std::strcmp(argv[i], "--max_steps") == 0) max_steps = std::atoi(argv[i + 1]);
  }
  splam::RunOptions options;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--window") == 0) options.smoother.window_poses = std::atoi(argv[i + 1]);
  }
  splam::Status s = splam::ParseMarginalizationPolicy(policy, &options.marginalization);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 2;
  }
  options.final_full_solve = false;
  std::printf("policy %s, window %d; a step = one graph pose (5 controls, odometry + range-bearing)\n\n",
              policy.c_str(), options.smoother.window_poses);
  std::printf("| steps | p50 ms | p99 ms | max ms | last 1000: p50 | p99 | max | active poses at end | window / full steps | seconds |\n"
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int steps = 1000; steps <= max_steps; steps *= 10) {
    splam::PointWorldOptions world;
    world.steps = 5 * steps;
    splam::PointWorldRun sim;
    s = splam::SimulatePointWorld(world, 7, &sim);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      return 1;
    }
    splam::Smoother smoother(options.smoother);
    splam::RunSummary run;
    options.progress = [&](int k, int n, const splam::UpdateSummary&) {
      if ((k + 1) % 10000 == 0 || k + 1 == n) std::fprintf(stderr, "\r%d/%d", k + 1, n);
    };
    s = splam::RunIncremental(sim.graph, options, &smoother, &run);
    std::fprintf(stderr, "\n");
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      return 1;
    }
    const std::vector<double>& ms = run.step_ms;
    const std::vector<double> tail(ms.end() - std::min<size_t>(1000, ms.size()), ms.end());
    std::printf("| %zu | %.3f | %.3f | %.2f | %.3f | %.3f | %.2f | %d | %d / %d | %.1f |\n", ms.size(),
                Percentile(ms, 0.5), Percentile(ms, 0.99),
                *std::max_element(ms.begin(), ms.end()), Percentile(tail, 0.5),
                Percentile(tail, 0.99), *std::max_element(tail.begin(), tail.end()),
                smoother.num_active_poses(), run.window_steps, run.full_steps, run.seconds);
    std::fflush(stdout);
  }
  return 0;
}
