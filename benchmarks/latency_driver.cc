// Per-step latency of incremental smoothing with marginalisation on long
// simulated point-landmark runs: does the step cost stay flat as the run
// grows? Prints p50 / p99 / max step times over the whole run and over its
// last 1000 steps, for 1k, 10k and 100k steps.
//
//   build/benchmarks/latency_driver [--policy lag:50] [--window 15]
//       [--max_steps 100000] [--drift_tolerance 1] [--csv PREFIX]
// --csv writes one record per step to PREFIX<steps>.csv.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "datasets/point_world_simulator.h"
#include "solvers/graph_runner.h"

namespace {

// Resident set size in MiB (VmRSS from /proc/self/status; 0 if unreadable).
double ResidentMiB() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      return std::atof(line.c_str() + 6) / 1024.0;
  }
  return 0.0;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1,
                    static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

double ThreadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * t.tv_sec + 1e-6 * t.tv_nsec;
}

}  // namespace

int main(int argc, char** argv) {
  std::string policy = "lag:50";
  int max_steps = 100000;
  std::string csv_prefix;  // --csv P: per-step records to P<steps>.csv
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--policy") == 0) policy = argv[i + 1];
    if (std::strcmp(argv[i], "--max_steps") == 0)
      max_steps = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--csv") == 0) csv_prefix = argv[i + 1];
  }
  splam::RunOptions options;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--window") == 0)
      options.smoother.window_poses = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--drift_tolerance") == 0) {
      options.smoother.drift_tolerance = std::atof(argv[i + 1]);
    }
    if (std::strcmp(argv[i], "--max_window_landmarks") == 0) {
      options.smoother.max_window_landmarks = std::atoi(argv[i + 1]);
    }
    if (std::strcmp(argv[i], "--solver") == 0) {
      const splam::Status solver =
          splam::ParseIncrementalSolver(argv[i + 1], &options.smoother);
      if (!solver.ok()) {
        std::fprintf(stderr, "--solver: %s\n", solver.message().c_str());
        return 2;
      }
    }
  }
  splam::Status s =
      splam::ParseMarginalizationPolicy(policy, &options.marginalization);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 2;
  }
  options.final_full_solve = false;
  std::printf(
      "policy %s, window %d, drift tolerance %g; a step = one graph pose (5 "
      "controls, odometry + range-bearing)\n\n",
      policy.c_str(), options.smoother.window_poses,
      options.smoother.drift_tolerance);
  std::printf(
      "| steps | p50 ms | p99 ms | max ms | last 1000: p50 | p99 | max | CPU "
      "p50 ms | CPU p99 ms | active poses at end | window / full steps | "
      "seconds | RSS MiB: start / 10 %% / end |\n"
      "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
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
    // RSS after 10 % and at the end of the run: with the state bounded by
    // marginalisation only the history of removed poses (what the planner
    // may read) and the input graph keep growing.
    double rss_10 = 0.0;
    const double rss_start = ResidentMiB();
    // Only what the slow-step breakdown needs (a whole UpdateSummary is
    // ~300 B with its strings and would be most of the RSS growth).
    struct StepRecord {
      int escalations;
      bool full;
      double update_ms;
      int window_poses;
      int iterations;  // LM iterations of the accepted window or full solve.
      bool drift;      // a full solve because the drift budget ran out.
      int residual_blocks;  // factors in that solve.
      int tangent;          // its free tangent dimensions.
      bool solved;          // a window or full solve (not composed / nothing).
    };
    std::vector<StepRecord> updates;
    updates.reserve(steps + 1);
    // CPU time of this thread from one step's callback to the next: the
    // step's own work (adding its pose and edges, Update, marginalisation)
    // without the time other processes took the core away. On a shared
    // machine the wall-clock tail is mostly that.
    std::vector<double> cpu_ms;
    cpu_ms.reserve(steps + 1);
    double last_cpu = ThreadCpuMs();
    options.progress = [&](int k, int n, const splam::UpdateSummary& u) {
      const double now = ThreadCpuMs();
      cpu_ms.push_back(now - last_cpu);
      last_cpu = now;
      const bool full = u.kind == splam::UpdateSummary::Kind::kFull;
      updates.push_back(
          {u.escalations, full, u.milliseconds, u.window_poses,
           full ? u.full.iterations : u.window.iterations, u.drift_solve,
           full ? u.full.residual_blocks : u.window.residual_blocks,
           full ? u.full.tangent_size : u.window.tangent_size,
           full || u.kind == splam::UpdateSummary::Kind::kWindow});
      if (k + 1 == n / 10) rss_10 = ResidentMiB();
      if ((k + 1) % 10000 == 0 || k + 1 == n)
        std::fprintf(stderr, "\r%d/%d", k + 1, n);
    };
    s = splam::RunIncremental(sim.graph, options, &smoother, &run);
    std::fprintf(stderr, "\n");
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      return 1;
    }
    const std::vector<double>& ms = run.step_ms;
    const std::vector<double> tail(ms.end() - std::min<size_t>(1000, ms.size()),
                                   ms.end());
    const double rss_end = ResidentMiB();
    std::printf(
        "| %zu | %.3f | %.3f | %.2f | %.3f | %.3f | %.2f | %.3f | %.3f | %d | "
        "%d / %d | %.1f | %.1f / %.1f / %.1f |\n",
        ms.size(), Percentile(ms, 0.5), Percentile(ms, 0.99),
        *std::max_element(ms.begin(), ms.end()), Percentile(tail, 0.5),
        Percentile(tail, 0.99), *std::max_element(tail.begin(), tail.end()),
        Percentile(cpu_ms, 0.5), Percentile(cpu_ms, 0.99),
        smoother.num_active_poses(), run.window_steps, run.full_steps,
        run.seconds, rss_start, rss_10, rss_end);
    // Where the slowest 1 % of steps spend their time: the Update() (window
    // or full solve, with its escalations) or the marginalisation after it.
    if (updates.size() == ms.size()) {
      const double p99 = Percentile(ms, 0.99);
      int slow = 0, escalated = 0, full = 0;
      double update_ms = 0, marg_ms = 0, window_poses = 0;
      for (size_t i = 0; i < ms.size(); ++i) {
        if (ms[i] < p99) continue;
        ++slow;
        escalated += updates[i].escalations > 0 ? 1 : 0;
        full += updates[i].full ? 1 : 0;
        update_ms += updates[i].update_ms;
        marg_ms += ms[i] - updates[i].update_ms;
        window_poses += updates[i].window_poses;
      }
      if (slow > 0) {
        std::fprintf(
            stderr,
            "steps >= p99 (%d): %d escalated, %d full; mean update %.2f ms, "
            "mean marginalisation %.2f ms, mean free poses %.1f\n",
            slow, escalated, full, update_ms / slow, marg_ms / slow,
            window_poses / slow);
      }
      if (!csv_prefix.empty()) {
        const std::string path =
            csv_prefix + std::to_string(ms.size()) + ".csv";
        std::ofstream csv(path);
        csv << "step,ms,cpu_ms,update_ms,full,drift,escalations,free_poses,"
               "iterations,residual_blocks,tangent\n";
        for (size_t i = 0; i < ms.size(); ++i) {
          const StepRecord& r = updates[i];
          csv << i << ',' << ms[i] << ',' << cpu_ms[i] << ',' << r.update_ms
              << ',' << r.full << ',' << r.drift << ',' << r.escalations << ','
              << r.window_poses << ',' << r.iterations << ','
              << r.residual_blocks << ',' << r.tangent << '\n';
        }
        if (!csv) std::fprintf(stderr, "cannot write %s\n", path.c_str());
      }
      // Each kind of step on its own: which kind sets the tail, and how long
      // its solves iterate.
      struct Kind {
        const char* name;
        std::vector<double> ms;
        double iterations = 0;
      } kinds[] = {{"window", {}},
                   {"window, escalated", {}},
                   {"full, drift budget", {}},
                   {"full, escalated", {}}};
      for (size_t i = 0; i < ms.size(); ++i) {
        const StepRecord& r = updates[i];
        if (!r.solved) continue;  // composed / nothing
        Kind& k =
            kinds[r.full ? (r.drift ? 2 : 3) : (r.escalations > 0 ? 1 : 0)];
        k.ms.push_back(ms[i]);
        k.iterations += r.iterations;
      }
      for (const Kind& k : kinds) {
        if (k.ms.empty()) continue;
        std::fprintf(stderr,
                     "  %-18s %6zu steps: p50 %.3f ms, p99 %.3f ms, mean %.1f "
                     "iterations\n",
                     k.name, k.ms.size(), Percentile(k.ms, 0.5),
                     Percentile(k.ms, 0.99), k.iterations / k.ms.size());
      }
    }
    std::fflush(stdout);
  }
  return 0;
}
