// Benchmark driver for `splam solve`: batch and incremental on manhattan,
// intel and victoria_park; prints a table of medians over --runs runs.
//
//   build/benchmarks/solve_driver [--runs 3] [--datasets DIR]
//
// DIR defaults to ../shared/datasets beside the source tree (victoria_park is
// also bundled in datasets/). Reference optima (g2o error form, cost =
// 1/2 sum ||whitened r||^2) are printed next to each final cost.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "datasets/format.h"
#include "datasets/initial_guess.h"
#include "solvers/graph_runner.h"

namespace {

struct Dataset {
  const char* name;
  const char* relative_path;
  double optimum;
};

constexpr Dataset kDatasets[] = {
    {"manhattan", "manhattan_g2o/manhattan.g2o", 1774.518},
    {"intel", "intel_g2o/intel.g2o", 22.5023},
    {"victoria_park", "victoria_park/victoria_park.txt", 3092.06},
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 3;
  std::string dir = std::string(SPLAM_SOURCE_DIR) + "/../shared/datasets";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--runs") == 0)
      runs = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--datasets") == 0) dir = argv[i + 1];
  }
  std::printf(
      "| dataset | mode | poses | factors | final cost | optimum | rel. gap | "
      "total s | max step ms | p99 step ms | full solves | cost before final "
      "solve |\n"
      "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Dataset& d : kDatasets) {
    std::string path = dir + "/" + d.relative_path;
    if (!std::filesystem::exists(path)) {
      const std::string bundled =
          std::string(SPLAM_SOURCE_DIR) + "/datasets/" + d.relative_path;
      if (!std::filesystem::exists(bundled)) {
        std::fprintf(stderr, "skipping %s: %s not found\n", d.name,
                     path.c_str());
        continue;
      }
      path = bundled;
    }
    splam::Graph graph;
    splam::Status s = splam::ReadDataset(path, nullptr, &graph);
    if (s.ok()) s = splam::CompleteInitialGuess(&graph, nullptr);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      return 1;
    }
    for (const char* mode : {"batch", "incremental"}) {
      std::vector<double> seconds, max_ms, p99_ms;
      splam::RunSummary last;
      for (int r = 0; r < runs; ++r) {
        splam::RunOptions options;
        splam::Smoother smoother(options.smoother);
        splam::RunSummary run;
        s = std::strcmp(mode, "batch") == 0
                ? splam::RunBatch(graph, options, &smoother, &run)
                : splam::RunIncremental(graph, options, &smoother, &run);
        if (!s.ok()) {
          std::fprintf(stderr, "%s\n", s.message().c_str());
          return 1;
        }
        seconds.push_back(run.seconds);
        max_ms.push_back(run.max_step_ms);
        p99_ms.push_back(run.p99_step_ms);
        last = run;
        std::fprintf(stderr, "%s %s run %d: %.3f s, cost %.6g\n", d.name, mode,
                     r + 1, run.seconds, run.final_cost);
      }
      const bool inc = std::strcmp(mode, "incremental") == 0;
      std::printf(
          "| %s | %s | %d | %d | %.4f | %.4f | %.2e | %.3f | %s | %s | %s | %s "
          "|\n",
          d.name, mode, last.poses, last.factors, last.final_cost, d.optimum,
          (last.final_cost - d.optimum) / d.optimum, Median(seconds),
          inc ? std::to_string(Median(max_ms)).substr(0, 6).c_str() : "-",
          inc ? std::to_string(Median(p99_ms)).substr(0, 6).c_str() : "-",
          inc ? std::to_string(last.full_steps).c_str() : "-",
          inc ? std::to_string(last.cost_before_final_solve).c_str() : "-");
      std::fflush(stdout);
    }
  }
  return 0;
}
