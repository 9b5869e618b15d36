// Line extraction of one 361-beam scan (target: < 100 us). Scans are
// simulated in the built-in office world at poses along the robot's route,
// with the thesis' range noise (sigma_r = 0.02 m).
//   build/benchmarks/line_extraction_benchmark
#include <benchmark/benchmark.h>

#include "datasets/internal/rng.h"
#include "datasets/laser_simulator.h"
#include "frontend/line_extraction.h"

namespace {

std::vector<splam::LaserScan> OfficeScans() {
  splam::World world;
  if (!splam::BuiltinWorld("office", &world).ok()) std::abort();
  splam::LaserWorldRun run;
  if (!splam::SimulateLaserWorld(world, splam::LaserWorldOptions(), 1, &run)
           .ok()) {
    std::abort();
  }
  return run.scans;
}

void BM_ExtractLines361(benchmark::State& state) {
  static const std::vector<splam::LaserScan> scans = OfficeScans();
  splam::LineExtractionOptions options;
  std::vector<splam::LineObservation> lines;
  size_t i = 0, total_lines = 0, calls = 0;
  for (auto _ : state) {
    const splam::LaserScan& scan = scans[i++ % scans.size()];
    if (!splam::ExtractLines(scan, options, &lines).ok()) std::abort();
    total_lines += lines.size();
    ++calls;
    benchmark::DoNotOptimize(lines.data());
  }
  state.counters["lines_per_scan"] =
      calls > 0 ? static_cast<double>(total_lines) / calls : 0.0;
}
BENCHMARK(BM_ExtractLines361)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
