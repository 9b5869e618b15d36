// splam consistency: Monte Carlo NEES of the robot pose for smoothing with
// each marginalisation policy, on simulated point-landmark worlds.
#include <gflags/gflags.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "bin/commands.h"
#include "datasets/point_world_simulator.h"
#include "factors/chi_square.h"
#include "solvers/estimator_comparison.h"
#include "solvers/graph_runner.h"
#include "viz/json.h"
#include "viz/plot.h"

DECLARE_string(out);  // defined with `splam solve`: one --out for every command
DECLARE_string(incremental_solver);   // bin/compare_command.cc
DECLARE_int32(max_window_landmarks);  // bin/compare_command.cc
DEFINE_int32(runs, 50, "Monte Carlo runs (each a new simulated world)");
DEFINE_int32(seed, 1, "seed of the first run (run i uses seed + i)");
DEFINE_int32(steps, 1000, "controls per run (a pose every 5 controls)");
DEFINE_string(
    policies, "full,lag:50,every:20,opportunistic",
    "comma-separated: full | lag:K | every:K | opportunistic[:SIGMA_M]");

namespace splam {
namespace {

constexpr char kHelp[] =
    R"(splam consistency - is the smoother's robot-pose covariance honest?

usage:
  splam consistency --out DIR [--runs 50] [--seed 1] [--steps 1000]
                    [--policies full,lag:50,every:20,opportunistic]

For each run a point-landmark world is simulated (datasets/point_world_simulator:
30 landmarks in 20 m x 20 m, unicycle with control noise, range-bearing sensor,
6 m range, +-90 deg field of view, known association). Each policy processes it
incrementally; after every step the newest pose's NEES e^T P^-1 e is computed
from the truth and the smoother's marginal covariance. Per step the NEES is
averaged over the runs; with N runs, N * NEES ~ chi2(3N), so the two-sided 95 %
bounds are chi2(0.025, 3N)/N and chi2(0.975, 3N)/N. ANEES is the mean of the
per-step averages over the run; a policy is consistent ("inside") when its ANEES
lies within the bounds.

writes:
  DIR/nees.svg        NEES per step for every policy, with the bounds
  DIR/summary.json    anees_low, anees_high, and for each policy P as spelled
                      on the command line: anees_P, inside_P
)";

struct PolicyRun {
  std::string name;
  MarginalizationOptions options;
  std::vector<double> nees_sum;  // per step, summed over runs
  std::vector<int> count;
  int failures = 0;
};

int Fail(const std::string& message, int code) {
  std::cerr << "splam consistency: " << message << "\n";
  return code;
}

}  // namespace

int ConsistencyCommand(int argc, char** argv) {
  std::string out_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h" || a == "-help" || a == "--helpfull") {
      std::cout << kHelp;
      return 0;
    }
  }
  const Status flag_syntax = CheckFlagSyntax(argc, argv);
  if (!flag_syntax.ok()) return Fail(flag_syntax.message(), 2);
  gflags::ParseCommandLineNonHelpFlags(&argc, &argv, /*remove_flags=*/true);
  out_dir = FLAGS_out;
  if (argc > 1)
    return Fail(std::string("unexpected argument '") + argv[1] + "'", 2);
  if (out_dir.empty()) return Fail("--out is required (see --help)", 2);
  if (FLAGS_runs < 1 || FLAGS_steps < 10)
    return Fail("--runs >= 1 and --steps >= 10", 2);
  std::vector<PolicyRun> policies;
  {
    std::vector<std::string> names;
    const Status listed = SplitFlagList("--policies", FLAGS_policies, &names);
    if (!listed.ok()) return Fail(listed.message(), 2);
    for (const std::string& name : names) {
      PolicyRun p;
      p.name = name;
      Status s = ParseMarginalizationPolicy(name, &p.options);
      if (!s.ok()) return Fail(s.message(), 2);
      policies.push_back(p);
    }
  }
  if (policies.empty()) return Fail("--policies is empty", 2);
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Fail("cannot create " + out_dir + ": " + ec.message(), 1);

  PointWorldOptions world;
  world.steps = FLAGS_steps;
  for (int r = 0; r < FLAGS_runs; ++r) {
    PointWorldRun sim;
    Status s =
        SimulatePointWorld(world, static_cast<uint32_t>(FLAGS_seed + r), &sim);
    if (!s.ok()) return Fail(s.message(), 1);
    for (PolicyRun& p : policies) {
      RunOptions options;
      options.final_full_solve = false;
      options.marginalization = p.options;
      options.smoother.max_window_landmarks = FLAGS_max_window_landmarks;
      s = ParseIncrementalSolver(FLAGS_incremental_solver, &options.smoother);
      if (!s.ok()) return Fail("--incremental_solver: " + s.message(), 2);
      std::string error;
      if (!options.smoother.IsValid(&error)) {
        return Fail("--max_window_landmarks: " + error, 2);
      }
      Smoother smoother(options.smoother);
      p.nees_sum.resize(sim.graph.poses.size(), 0.0);
      p.count.resize(sim.graph.poses.size(), 0);
      options.progress = [&](int k, int, const UpdateSummary&) {
        const PoseId id = sim.graph.poses[k].id;
        Eigen::MatrixXd cov;
        if (k == 0 || !smoother.MarginalCovariance({id}, {}, &cov).ok()) {
          if (k > 0) ++p.failures;
          return;
        }
        const double nees = PoseNees(smoother.Pose(id), cov, sim.true_poses[k]);
        if (!std::isfinite(nees)) {
          ++p.failures;
          return;
        }
        p.nees_sum[k] += nees;
        ++p.count[k];
      };
      RunSummary run;
      s = RunIncremental(sim.graph, options, &smoother, &run);
      if (!s.ok()) return Fail(p.name + ": " + s.message(), 1);
    }
    std::fprintf(stderr, "\rrun %d/%d", r + 1, FLAGS_runs);
  }
  std::fprintf(stderr, "\n");

  double low = 0, high = 0;
  NeesBounds(3, FLAGS_runs, &low, &high);
  JsonObject json;
  json.Set("runs", FLAGS_runs);
  json.Set("steps", FLAGS_steps);
  json.Set("seed", FLAGS_seed);
  json.Set("anees_low", low);
  json.Set("anees_high", high);
  std::vector<PlotSeries> series;
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c",
                           "#9467bd", "#ff7f0e", "#8c564b"};
  std::printf("robot-pose ANEES over %d runs, 95 %% bounds [%.3f, %.3f]\n",
              FLAGS_runs, low, high);
  std::printf(
      "| policy | ANEES | inside | covariance failures "
      "|\n|---|---:|---|---:|\n");
  for (size_t i = 0; i < policies.size(); ++i) {
    PolicyRun& p = policies[i];
    PlotSeries curve;
    curve.label = p.name;
    curve.colour = colours[i % 6];
    double sum = 0.0;
    int steps = 0;
    for (size_t k = 0; k < p.nees_sum.size(); ++k) {
      if (p.count[k] == 0) continue;
      const double avg = p.nees_sum[k] / p.count[k];
      curve.x.push_back(static_cast<double>(k));
      curve.y.push_back(avg);
      sum += avg;
      ++steps;
    }
    const double anees = steps > 0 ? sum / steps : 0.0;
    const bool inside = anees >= low && anees <= high;
    json.Set("anees_" + p.name, anees);
    json.Set("inside_" + p.name, inside);
    std::printf("| %s | %.3f | %s | %d |\n", p.name.c_str(), anees,
                inside ? "yes" : "no", p.failures);
    series.push_back(curve);
  }
  PlotSeries lo, hi;
  lo.label = "95 % bounds";
  lo.colour = hi.colour = "#555";
  lo.dashed = hi.dashed = true;
  hi.label = "";
  for (const PlotSeries& c : series) {
    if (!c.x.empty()) {
      lo.x = hi.x = {c.x.front(), c.x.back()};
      break;
    }
  }
  lo.y = {low, low};
  hi.y = {high, high};
  series.push_back(lo);
  series.push_back(hi);
  PlotOptions po;
  po.title = "Robot-pose NEES, " + std::to_string(FLAGS_runs) + " runs";
  po.subtitle =
      "average over runs per step; dashed: two-sided 95 % chi-square bounds";
  po.x_label = "step (graph pose)";
  po.y_label = "NEES";
  po.y_min = 0.0;
  po.y_max = std::max(8.0, 2.0 * high);
  Status s = WriteLinePlotSvg(out_dir + "/nees.svg", series, po);
  if (s.ok()) s = json.Write(out_dir + "/summary.json");
  if (!s.ok()) return Fail(s.message(), 1);
  std::printf("wrote %s/nees.svg and summary.json\n", out_dir.c_str());
  return 0;
}

}  // namespace splam
