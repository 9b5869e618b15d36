// splam solve: read a dataset, estimate (batch or incremental), write the
// estimate, a TUM trajectory, an SVG map and a summary.
#include <gflags/gflags.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>

#include "bin/commands.h"
#include "datasets/format.h"
#include "datasets/g2o_reader.h"
#include "datasets/g2o_writer.h"
#include "datasets/initial_guess.h"
#include "datasets/tum_writer.h"
#include "datasets/victoria_park_reader.h"
#include "factors/chi_square.h"
#include "solvers/graph_runner.h"
#include "viz/json.h"
#include "viz/map_svg.h"

DECLARE_string(incremental_solver);  // bin/compare_command.cc
DEFINE_string(input, "", "dataset file (g2o, TORO .graph, Victoria Park .txt)");
DEFINE_string(format, "auto", "input format: auto | g2o | toro | victoria");
DEFINE_string(mode, "incremental", "batch | incremental");
DEFINE_string(out, "", "output directory (created if missing)");
DEFINE_int32(window, 15, "incremental: poses re-optimised per step");
DEFINE_double(
    window_probability, 0.9999,
    "incremental: chi-square probability of the window acceptance test");
DEFINE_double(boundary_tolerance, 0.2,
              "incremental: largest cost decrease that freeing a window's "
              "boundary may promise");
DEFINE_int32(max_iterations, 100,
             "Levenberg-Marquardt iterations per full solve");
DEFINE_bool(final_solve, true, "incremental: one full solve at the end");
DEFINE_bool(progress, true, "incremental: progress bar on stderr");
DEFINE_bool(verbose, false,
            "incremental: log every step that needed more than a window");
DEFINE_string(loss, "",
              "robust loss per factor family, e.g. loop=cauchy:1,odom=huber:2");
DEFINE_string(outlier_rejection, "none",
              "false loop closures: none | dcs[:PHI]");

namespace splam {
namespace {

constexpr char kHelp[] =
    R"(splam solve - estimate a trajectory and map from a dataset file

usage:
  splam solve --input FILE --out DIR [--mode batch|incremental] [flags]

writes:
  DIR/estimate.g2o     the estimate (VERTEX_SE2 / VERTEX_XY) with the input's edges
  DIR/trajectory.tum   poses as "timestamp x y z qx qy qz qw" (pose id as timestamp)
  DIR/map.svg          trajectory, landmarks and the initial guess (faded)
  DIR/summary.json     poses, landmarks, factors, costs (1/2 sum ||whitened r||^2),
                       iterations, seconds, max_step_ms, ...

modes:
  batch        one Levenberg-Marquardt solve of everything from the initial guess
               (vertex values, or odometry composed where a file has none)
  incremental  pose by pose, as a robot would: odometry-only steps are composed,
               other steps solve a window of recent poses; a full solve runs when
               the window cannot absorb the new measurements, and once at the end

flags:
  --input FILE        dataset; the format is recognised from the content
  --format F          auto | g2o | toro | victoria           (default auto)
  --mode M            batch | incremental                     (default incremental)
  --out DIR           output directory, created if missing
  --window N          incremental: poses re-optimised per step (default 15)
  --window_probability P  incremental: a window is accepted only if its cost
                      rises by less than chi2(P, new residual dims)/2 (default 0.9999)
  --boundary_tolerance T  incremental: ... and if freeing the poses and landmarks
                      held fixed at its boundary would lower the cost by at most
                      T (one Gauss-Newton step each; default 0.2). Otherwise the
                      step is rolled back and retried on a window grown by graph
                      distance (15, 120, 960, ... hops), up to a full solve.
                      Smaller T = closer to the optimum at every step, slower.
  --max_iterations N  iterations per full solve              (default 100)
  --incremental_solver S  incremental: builtin | ceres, the solver of the
                      solves inside each step (default builtin: Ceres 2.1's
                      Levenberg-Marquardt rules on dense normal equations, for
                      solves of at most 120 free dimensions; larger ones and
                      the final solve use Ceres)
  --final_solve=B     incremental: full solve at the end      (default true)
  --progress=B        incremental: progress bar on stderr     (default true)
  --verbose           incremental: log each step whose first window was rejected
  --loss SPEC         robust loss per factor family: FAMILY=LOSS[,FAMILY=LOSS...]
                      families odom, loop (relative poses between poses not
                      adjacent in the file), landmark, prior; losses none,
                      huber[:a], cauchy[:a], dcs[:phi] (scale default 1). The
                      reported costs are the robust costs. Default: least squares.
  --outlier-rejection M  none | dcs[:PHI]: dynamic covariance scaling (Agarwal
                      et al. 2013) on loop closures, phi default chi2(0.99, 3) =
                      11.34 (inside the 99 % gate: full weight): a closure
                      whose chi2 exceeds phi is scaled by 2 phi/(phi + chi2).
                      The summary counts closures left with weight < 0.1
                      ("rejected"). Same as --loss loop=dcs:PHI.

exit status: 0 success; 1 bad input or unwritable output; 2 bad flags;
             3 the solver did not converge (outputs are still written).

example:
  splam solve --input datasets/victoria_park/victoria_park.txt --out out/vp
)";

class ProgressBar {
 public:
  ProgressBar(bool enabled, bool verbose)
      : enabled_(enabled), verbose_(verbose) {}
  void Update(int step, int total, const UpdateSummary& u) {
    if (verbose_ && u.escalations > 0) {
      std::fprintf(stderr,
                   "\rstep %d: %d window(s) rejected; accepted %s solve over "
                   "%d poses (cost rise %.3g, bound %.3g; boundary %.3g), %d "
                   "iterations, %.1f ms\n",
                   step, u.escalations, UpdateKindName(u.kind), u.window_poses,
                   u.cost_rise, u.rise_bound, u.boundary_decrease,
                   u.kind == UpdateSummary::Kind::kFull ? u.full.iterations
                                                        : u.window.iterations,
                   u.milliseconds);
    }
    if (!enabled_) return;
    if (u.kind == UpdateSummary::Kind::kFull) ++full_;
    const int percent = total > 0 ? (100 * (step + 1)) / total : 100;
    if (percent == last_percent_ && step + 1 != total) return;
    last_percent_ = percent;
    const int filled = percent / 4;
    std::fprintf(stderr, "\r[%s%s] %3d%%  pose %d/%d  full solves %d",
                 std::string(filled, '#').c_str(),
                 std::string(25 - filled, ' ').c_str(), percent, step + 1,
                 total, full_);
    if (step + 1 == total) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_;
  bool verbose_;
  int last_percent_ = -1;
  int full_ = 0;
};

int Fail(const std::string& message, int code) {
  std::cerr << "splam solve: " << message << "\n";
  return code;
}

}  // namespace

int SolveCommand(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h" || a == "-help" || a == "--helpfull") {
      std::cout << kHelp;
      return 0;
    }
  }
  gflags::SetUsageMessage("splam solve --input FILE --out DIR");
  const Status flag_syntax = CheckFlagSyntax(argc, argv);
  if (!flag_syntax.ok()) return Fail(flag_syntax.message(), 2);
  gflags::ParseCommandLineNonHelpFlags(&argc, &argv, /*remove_flags=*/true);
  if (argc > 1)
    return Fail(
        std::string("unexpected argument '") + argv[1] + "' (see --help)", 2);
  if (FLAGS_input.empty()) return Fail("--input is required (see --help)", 2);
  if (FLAGS_out.empty()) return Fail("--out is required (see --help)", 2);
  if (FLAGS_mode != "batch" && FLAGS_mode != "incremental") {
    return Fail("--mode must be batch or incremental, not '" + FLAGS_mode + "'",
                2);
  }
  RunOptions options;
  options.smoother.window_poses = FLAGS_window;
  {
    const Status solver =
        ParseIncrementalSolver(FLAGS_incremental_solver, &options.smoother);
    if (!solver.ok())
      return Fail("--incremental_solver: " + solver.message(), 2);
  }
  options.smoother.full_solve_chi2_probability = FLAGS_window_probability;
  options.smoother.boundary_decrease_tolerance = FLAGS_boundary_tolerance;
  options.smoother.max_iterations = FLAGS_max_iterations;
  options.final_full_solve = FLAGS_final_solve;
  if (!FLAGS_loss.empty()) {
    const Status ls = ParseFamilyLosses(FLAGS_loss, &options.smoother);
    if (!ls.ok()) return Fail("--loss: " + ls.message(), 2);
  }
  if (FLAGS_outlier_rejection != "none") {
    LossSpec dcs;
    const Status ls = ParseLossSpec(FLAGS_outlier_rejection, &dcs);
    // Without a scale, phi = the 99 % chi-square quantile of a 3-DOF
    // relative pose (11.34): a closure inside that gate keeps its full
    // weight. The paper's phi = 1 fails on manhattan from odometry even
    // without outliers (README, outlier table).
    if (ls.ok() && FLAGS_outlier_rejection == "dcs")
      dcs.scale = ChiSquareQuantile(0.99, 3);
    if (!ls.ok() || dcs.kind != LossKind::kDcs) {
      return Fail("--outlier-rejection must be none or dcs[:PHI], not '" +
                      FLAGS_outlier_rejection + "'",
                  2);
    }
    LossSpec& loop =
        options.smoother.losses[static_cast<int>(FactorFamily::kLoop)];
    if (loop.robust()) {
      return Fail(
          "--outlier-rejection and --loss loop=... both set the loop "
          "closures' loss; give one",
          2);
    }
    loop = dcs;
  }
  std::string error;
  if (!options.smoother.IsValid(&error)) {
    // The smoother names its options; say the flags that set them.
    for (const auto& [option, flag] :
         {std::pair<std::string, std::string>{"window_poses", "--window"},
          {"full_solve_chi2_probability", "--window_probability"},
          {"boundary_decrease_tolerance", "--boundary_tolerance"},
          {"max_iterations", "--max_iterations"}}) {
      for (size_t at = error.find(option); at != std::string::npos;
           at = error.find(option, at + flag.size())) {
        const char before = at > 0 ? error[at - 1] : ' ';
        // Whole names only: not window_max_iterations, nor a flag already.
        if (std::isalnum(static_cast<unsigned char>(before)) || before == '_' ||
            before == '-') {
          continue;
        }
        error.replace(at, option.size(), flag);
      }
    }
    return Fail("bad flags: " + error, 2);
  }

  Graph graph;
  Status s;
  DatasetFormat format = DatasetFormat::kG2o;
  if (FLAGS_format == "auto") {
    s = ReadDataset(FLAGS_input, &format, &graph);
  } else {
    s = ParseFormatName(FLAGS_format, &format);
    if (!s.ok()) return Fail(s.message(), 2);
    s = format == DatasetFormat::kVictoriaPark
            ? ReadVictoriaPark(FLAGS_input, &graph)
            : ReadG2o(FLAGS_input, &graph);
  }
  if (!s.ok()) return Fail(s.message(), 1);
  InitialGuessReport guess;
  s = CompleteInitialGuess(&graph, &guess);
  if (!s.ok()) return Fail(s.message(), 1);
  Estimate initial;
  for (const PoseVertex& p : graph.poses) initial.poses[p.id] = p.initial;
  for (const LandmarkVertex& l : graph.landmarks)
    initial.landmarks[l.id] = l.initial;

  std::error_code ec;
  std::filesystem::create_directories(FLAGS_out, ec);
  if (ec)
    return Fail(
        "cannot create output directory " + FLAGS_out + ": " + ec.message(), 1);

  std::cerr << "splam solve: " << FLAGS_input << ": " << graph.poses.size()
            << " poses, " << graph.landmarks.size() << " landmarks, "
            << graph.edges.size() << " edges; " << FLAGS_mode << " mode\n";
  Smoother smoother(options.smoother);
  RunSummary run;
  ProgressBar bar(FLAGS_progress && FLAGS_mode == "incremental", FLAGS_verbose);
  options.progress = [&bar](int k, int n, const UpdateSummary& u) {
    bar.Update(k, n, u);
  };
  s = FLAGS_mode == "batch" ? RunBatch(graph, options, &smoother, &run)
                            : RunIncremental(graph, options, &smoother, &run);
  if (!s.ok()) return Fail(s.message(), 1);
  const Estimate estimate = smoother.GetEstimate();

  const std::string dir = FLAGS_out + "/";
  s = WriteG2o(dir + "estimate.g2o", graph, estimate);
  if (s.ok()) s = WriteTum(dir + "trajectory.tum", estimate, nullptr);
  MapSvgOptions svg;
  {
    std::ostringstream title;
    title << std::filesystem::path(FLAGS_input).filename().string() << " - "
          << FLAGS_mode << ", cost " << run.final_cost;
    svg.title = title.str();
  }
  if (s.ok())
    s = WriteMapSvg(dir + "map.svg", graph, &initial, estimate, nullptr, svg);
  JsonObject json;
  json.Set("input", FLAGS_input);
  json.Set("format", FormatName(format));
  json.Set("mode", FLAGS_mode);
  json.Set("poses", run.poses);
  json.Set("landmarks", run.landmarks);
  json.Set("factors", run.factors);
  json.Set("components", run.components);
  json.Set("initial_cost", run.initial_cost);
  json.Set("final_cost", run.final_cost);
  json.Set("iterations", run.iterations);
  json.Set("seconds", run.seconds);
  json.Set("max_step_ms", run.max_step_ms);
  json.Set("converged", run.converged);
  json.Set("message", run.message);
  for (int f = 0; f < kNumFactorFamilies; ++f) {
    json.Set(
        std::string("loss_") + FactorFamilyName(static_cast<FactorFamily>(f)),
        LossSpecText(options.smoother.losses[f]));
  }
  const std::vector<FactorWeight> loops =
      smoother.RelativePoseWeights(FactorFamily::kLoop);
  int rejected = 0;
  for (const FactorWeight& w : loops) rejected += w.weight < 0.1 ? 1 : 0;
  json.Set("loop_closures", static_cast<int>(loops.size()));
  json.Set("loop_closures_rejected", rejected);
  if (FLAGS_mode == "incremental") {
    json.Set("steps", run.steps);
    json.Set("composed_steps", run.composed_steps);
    json.Set("window_steps", run.window_steps);
    json.Set("full_steps", run.full_steps);
    json.Set("p50_step_ms", run.p50_step_ms);
    json.Set("p99_step_ms", run.p99_step_ms);
    json.Set("cost_before_final_solve", run.cost_before_final_solve);
    json.Set("final_solve_seconds", run.final_solve_seconds);
  }
  if (s.ok()) s = json.Write(dir + "summary.json");
  if (!s.ok()) return Fail(s.message(), 1);

  std::printf(
      "%s (%s, %s)\n  poses %d  landmarks %d  factors %d  components %d\n"
      "  cost %.6g -> %.6g  iterations %d  %.3f s  converged %s\n",
      FLAGS_input.c_str(), FormatName(format), FLAGS_mode.c_str(), run.poses,
      run.landmarks, run.factors, run.components, run.initial_cost,
      run.final_cost, run.iterations, run.seconds,
      run.converged ? "yes" : "no");
  if (options.smoother.losses[static_cast<int>(FactorFamily::kLoop)].robust()) {
    std::printf("  loop closures %zu, rejected (weight < 0.1) %d\n",
                loops.size(), rejected);
  }
  if (FLAGS_mode == "incremental") {
    std::printf(
        "  steps %d: composed %d, window %d, full %d;  step ms p50 %.3f  p99 "
        "%.3f  max %.1f\n  cost before final solve %.6g; final solve %.3f s\n",
        run.steps, run.composed_steps, run.window_steps, run.full_steps,
        run.p50_step_ms, run.p99_step_ms, run.max_step_ms,
        run.cost_before_final_solve, run.final_solve_seconds);
  }
  std::printf("  wrote %sestimate.g2o, trajectory.tum, map.svg, summary.json\n",
              dir.c_str());
  if (!run.converged) {
    std::cerr << "splam solve: the solver did not converge: " << run.message
              << "\n";
    return 3;
  }
  return 0;
}

}  // namespace splam
