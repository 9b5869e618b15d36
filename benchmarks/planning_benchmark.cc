// EETS plan time over D in 1..5, N_omega in {3, 5, 9}, 1 and 2 robots
// (2 targets, the 3.8.1 world of seed 1), and the speed-up of prefix sharing
// over a naive EETS that recomputes every leaf from the root.
//
//   build/benchmarks/planning_benchmark [max_leaves=1e7] [naive_max_leaves=2e5]
//
// Prints a markdown table of medians. Cells whose joint tree has more than
// max_leaves leaves are skipped (2 robots, N_omega = 9, D = 5 has 81^5).
#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "datasets/target_scenario.h"
#include "planning/target_mission.h"
#include "planning/target_planning.h"

namespace splam {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2]
                      : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct Timing {
  double median_ms = 0;
  EetsResult result;
};

Timing TimeIt(const BearingTargetModel& model, const EetsOptions& options) {
  std::vector<double> ms;
  Timing t;
  const auto start = std::chrono::steady_clock::now();
  while (ms.size() < 5 ||
         (ms.size() < 200 && std::chrono::duration<double>(
                                 std::chrono::steady_clock::now() - start)
                                     .count() < 0.3)) {
    const auto a = std::chrono::steady_clock::now();
    t.result = RunEets(model, options);
    ms.push_back(std::chrono::duration<double, std::milli>(
                     std::chrono::steady_clock::now() - a)
                     .count());
    if (ms.size() >= 3 && ms.back() > 2000) break;
  }
  t.median_ms = Median(ms);
  return t;
}

int Main(int argc, char** argv) {
  const double max_leaves = argc > 1 ? std::atof(argv[1]) : 1e7;
  const double naive_max_leaves = argc > 2 ? std::atof(argv[2]) : 2e5;
  TargetScenario2d world;
  const Status made = MakeTargetScenario2d({}, 1, &world);
  if (!made.ok()) {
    std::fprintf(stderr, "planning_benchmark: %s\n", made.message().c_str());
    return 1;
  }
  std::printf(
      "| robots | N_omega | D | leaves | median ms | predictions | "
      "threads | naive ms | naive / shared |\n"
      "|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (int robots : {1, 2}) {
    for (int n : {3, 5, 9}) {
      for (int d = 1; d <= 5; ++d) {
        const double leaves = std::pow(static_cast<double>(n), d * robots);
        if (leaves > max_leaves) {
          std::printf("| %d | %d | %d | %.3g | skipped | | | | |\n", robots, n,
                      d, leaves);
          continue;
        }
        TargetScenario2d w = world;
        w.robot_start.resize(robots);
        const TargetPlanningSetup setup = SetupForScenario(w, n);
        std::vector<Eigen::Vector3d> poses(w.robot_start.begin(),
                                           w.robot_start.end());
        std::vector<Eigen::Matrix2d> info;
        std::vector<NoGoZone> zones;
        for (size_t j = 0; j < w.targets.size(); ++j) {
          info.push_back(w.prior_covariances[j].inverse());
          zones.push_back({w.prior_means[j], w.nogo_radius_m});
        }
        const BearingTargetModel model(setup.robots, poses, w.prior_means, info,
                                       zones, ObjectiveKind::kMinEigenvalue);
        EetsOptions options;
        options.horizon = d;
        options.max_doublings = 0;  // time one tree, not the doubling retry
        const Timing shared = TimeIt(model, options);
        char naive[64] = "", ratio[64] = "";
        if (leaves <= naive_max_leaves) {
          EetsOptions naive_options = options;
          naive_options.share_prefixes = false;
          naive_options.num_threads = 1;
          const Timing t = TimeIt(model, naive_options);
          std::snprintf(naive, sizeof naive, "%.4g", t.median_ms);
          std::snprintf(ratio, sizeof ratio, "%.1f",
                        t.median_ms / shared.median_ms);
          if (t.result.options != shared.result.options) {
            std::fprintf(stderr, "naive and shared EETS disagree!\n");
            return 1;
          }
        }
        std::printf("| %d | %d | %d | %.3g | %.4g | %lld | %d | %s | %s |\n",
                    robots, n, d, leaves, shared.median_ms,
                    static_cast<long long>(shared.result.summary.predictions),
                    shared.result.summary.threads_used, naive, ratio);
        std::fflush(stdout);
      }
    }
  }
  return 0;
}

}  // namespace
}  // namespace splam

int main(int argc, char** argv) { return splam::Main(argc, argv); }
