// splam active: point-feature active SLAM trials (thesis chapter 4): the
// closed loop of planning/active_slam_loop.h on the thesis' presets.
#include <gflags/gflags.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bin/commands.h"
#include "factors/angle.h"
#include "factors/chi_square.h"
#include "planning/active_slam_loop.h"
#include "solvers/graph_runner.h"
#include "viz/json.h"
#include "viz/plot.h"
#include "viz/svg.h"
#include "viz/text_file.h"

DECLARE_string(out);      // defined with `splam solve`
DECLARE_int32(seed);      // defined with `splam consistency`
DECLARE_int32(steps);     // defined with `splam consistency`
DECLARE_string(planner);  // defined with `splam targets`
DECLARE_int32(horizon);   // defined with `splam targets`
DECLARE_int32(options);   // defined with `splam targets`
DECLARE_int32(trials);    // defined with `splam targets`
DECLARE_int32(threads);   // defined with `splam targets`
DECLARE_string(preset);   // defined with `splam compare`
DECLARE_bool(progress);   // defined with `splam solve`
DEFINE_string(world, "points", "active: the simulated world (points)");
DECLARE_string(marg);  // defined with `splam compare`
DEFINE_string(estimator, "ekf",
              "active: ekf | smoother (the planner gets the smoother's "
              "marginal covariance of the newest pose and the features)");
DEFINE_string(attractor_placement, "reachable",
              "active mpc+attractor: reachable (bearing clamped to the field "
              "of view, so the attractor is in view now; thesis L1130) | line "
              "(straight towards the reference at sensor range, the literal "
              "4.5.2)");
DEFINE_double(attractor_distance, 0.0,
              "active mpc+attractor: distance from the robot at which the "
              "attractor is placed, m (0: the sensor range, thesis 4.5.2)");
DEFINE_double(explored_margin_sigma, 2.0,
              "active mpc+attractor: the planner removes an exploration point "
              "once within sensor range minus this many sigma of the robot "
              "position (0: the thesis' rule)");
DEFINE_int32(anchor_steps, 30,
             "active mpc+attractor: plain MPC for this many first steps, "
             "while the pose is still tied to the known start (0: explore "
             "from the first step, as the thesis)");
DEFINE_bool(stage_two_tour, true,
            "active mpc+attractor: in stage (ii) visit the features in turn, "
            "worst first (false: the worst-defined feature every time)");
DEFINE_double(localise_threshold, 0.1,
              "active mpc+attractor: improve localisation when the robot "
              "position's max eigenvalue exceeds this, m^2 (thesis 4.5.4)");
DEFINE_double(localise_release, -1,
              "active mpc+attractor: once improving localisation, keep on "
              "until the robot is below this fraction of the threshold, in "
              "(0, 1] (1: the thesis; -1: 1 with the EKF, 0.5 with the "
              "smoother, whose trials otherwise cycle between the improve "
              "modes)");
DEFINE_double(map_threshold, 0.2,
              "active mpc+attractor: improve the map when a feature's max "
              "eigenvalue exceeds this, m^2 (thesis 4.5.4)");
DEFINE_double(well_defined, 0.02,
              "active mpc+attractor: a feature is well defined below this "
              "max eigenvalue, m^2; improve localisation steers to the "
              "nearest such feature (thesis 4.5.4)");
DEFINE_double(poorly_defined, 0.2,
              "active mpc+attractor: a feature is poorly defined above this "
              "max eigenvalue, m^2; improve map steers to the nearest such "
              "feature (thesis 4.5.4)");
DEFINE_double(sensor_range, 0.0,
              "active: the sensor's range, m (inf: no range limit); when "
              "not given, the preset's (ch4-noise: none, ch4-attractor: 5)");
DEFINE_double(fov_half_deg, 0.0,
              "active: half the sensor's field of view, degrees, in "
              "(0, 180] (180: all round; 22.5 is 4.4.3's +-pi/8); when not "
              "given, the preset's (ch4-noise: 180, ch4-attractor: 45)");
DEFINE_int32(noise_level, 0,
             "active ch4-noise: process noise column of Table 4-1 (0..3: "
             "0.03 m/s, 3 deg/s ... 0.06 m/s, 6 deg/s)");

namespace splam {
namespace {

constexpr char kHelp[] =
    R"(splam active - point-feature active SLAM (thesis chapter 4)

usage:
  splam active --world points --preset ch4-noise|ch4-attractor --out DIR
               [--planner random|fixed|mpc|mpc+attractor] [--horizon 3]
               [--options N] [--estimator ekf|smoother] [--marg full]
               [--window_poses 15] [--window_iterations 10]
               [--drift_tolerance 0.05]
               [--trials 6] [--seed 1] [--steps T] [--noise_level 0..3]
               [--threads 1] [--attractor_placement reachable|line]
               [--attractor_distance M] [--explored_margin_sigma 2]
               [--stage_two_tour=true] [--localise_threshold 0.1]
               [--localise_release -1] [--map_threshold 0.2]
               [--well_defined 0.02] [--poorly_defined 0.2]
               [--anchor_steps 30] [--sensor_range M] [--fov_half_deg A]

Each trial k (world and noise seed seed + k): simulate -> estimate -> plan ->
act. The estimator is the EKF or the smoother (one pose per step, odometry
and range-bearing factors, incremental updates; --marg full keeps every pose,
lag:K etc. as in `splam compare`); the planner gets the belief's mean and its
joint covariance of the current pose and the features (the smoother's from
a CHOLMOD marginal covariance query per step).
The planner minimises trace(P)/rows after D steps over the EKF-predicted
covariance (zero innovations, features predicted from the mean), EETS over
N_omega turn rates at 0.2 m/s, dt 0.4 s; 0.3 m no-go zones around the
estimated features and the 20 m x 20 m box; stop and turn when nothing is
feasible. mpc+attractor adds the three-mode state machine and the attractor
(4.5); its thresholds are the thesis' (0.02 / 0.2 / 0.1 / 0.2). Beyond the
thesis (each can be switched off): the attractor is kept in the field of
view (reachable), the planner forgets an exploration point only when it is
in range with 2 sigma of margin, stage (ii) tours the features, and the
first 30 steps are plain MPC (--anchor_steps): the start is the only
absolute information, and 30 looks at the first features while the pose
is still tied to it average their ranges down before the robot leaves.
presets:
  ch4-noise      Table 4-1: 20 features, N_omega 3, T 1000, no sensor limits,
                 --noise_level picks the process noise
  ch4-attractor  Table 4-2: 22 features (3 in view at start), range 5 m,
                 FOV +-pi/4, N_omega 5, T 3000
  --sensor_range and --fov_half_deg replace a preset's sensor limits
  (ch4-attractor then places its 3 start features in view of that sensor);
  summary.json echoes them as sensor_range_m (null: no limit) and
  fov_half_deg, and table.md names them.

writes:
  DIR/summary.json    flat means over trials: coverage_pct,
                      steps_to_full_coverage (-1 if no trial got there; mean
                      over the trials that did), trace_per_row,
                      final_sq_error_per_row (e^T e / rows of the final
                      pose and map against the truth: what trace_per_row
                      predicts, equal in expectation if consistent),
                      ms_per_plan,
                      infeasible_stops (plans with no feasible branch),
                      escape_moves (those of them made from an estimate
                      already past the box limit or inside a no-go zone:
                      the control heads out instead of turning in place),
                      features_found, pose_nees (mean
                      pose NEES over the steps, 3 if consistent),
                      final_nees_per_dof (the final pose-and-map NEES
                      summed over the final_nees_trials trials, divided
                      by its final_nees_dof degrees of freedom: 1 if the
                      final trace is honest) with its chi2 95 % band
                      final_nees_per_dof_lo / _hi,
                      rigid_fraction (the share of the final features'
                      covariance trace that is one rigid motion of the map
                      about the start) with its rotation and translation
                      sigmas, rigid_rotation_sigma_deg and
                      rigid_translation_sigma_m (means over the
                      rigid_trials trials with 2 or more features; -1 if
                      none), start_rotation_sigma0_deg and
                      start_rotation_sigma_deg (how well the features
                      seen from the start fix the map's rotation about it,
                      right after that first look and at the end),
                      start_rotation_trace_per_row (the trace per row
                      that rotation alone leaves in the final map; means
                      over the start_rotation_trials trials where both are
                      defined, -1 if none),
                      start_conditional_trace_per_row (the final
                      trace/rows if the features seen from the start were
                      known exactly: the part the path after the start
                      shapes; mean over the start_conditional_trials
                      trials where it is defined, -1 if none), the mode
                      thresholds in force (well_defined, poorly_defined,
                      localise_threshold, map_threshold), ...
  DIR/trial_K.csv     per step: truth, estimate, trace/rows, pose NEES,
                      coverage, mode, attractor, reference, plan ms,
                      stop reason (searched, horizon_doubled,
                      random_feasible, no_feasible_control: stop and turn,
                      escape: head out of a crossed constraint)
  DIR/trial_K_modes.txt  every mode change with its reason
  DIR/trial_K.svg     path (coloured by mode), feature 3-sigma ellipses,
                      attractors, exploration grid
  DIR/coverage.svg    coverage over time, all trials
  DIR/trace.svg       trace(P)/rows over time, all trials (ch4-attractor:
                      with the thesis' 0.0048)
  DIR/table.md        per-trial table beside the thesis' numbers
)";

int Fail(const std::string& message, int code) {
  std::cerr << "splam active: " << message << "\n";
  return code;
}

std::string Fmt(double v, int precision = 4) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", precision, v);
  return buf;
}

const char* ModeColour(const std::string& mode) {
  if (mode == "explore") return "#2ca02c";
  if (mode == "improve_localisation") return "#d62728";
  if (mode == "improve_map") return "#9467bd";
  return "#1f77b4";
}

Status WriteTrialSvg(const std::string& path, const ActiveWorld& world,
                     const ActiveSlamSetup& setup, const ActiveRunResult& r,
                     const std::string& title) {
  const double h = setup.world_half_size_m;
  SvgCanvas svg(-h, -h, h, h, 1000);
  const double ui = svg.ui_scale();
  const std::vector<Eigen::Vector2d> box = {
      {-h, -h}, {h, -h}, {h, h}, {-h, h}, {-h, -h}};
  svg.Polyline(box, "#2ca02c", 1.5 * ui);
  for (const Eigen::Vector2d& p : r.exploration_points) {
    svg.Circle(p, 2.0 * ui, "#9ecae1", 0.8);
  }
  std::vector<Eigen::Vector2d> truth;
  for (const ActiveStepRecord& rec : r.records) {
    truth.push_back(rec.true_pose.head<2>());
  }
  svg.Polyline(truth, "#9a9a9a", 1.0 * ui, 0.8, true);
  // The estimated path, one polyline per run of the same mode.
  std::vector<Eigen::Vector2d> run;
  std::string mode;
  for (const ActiveStepRecord& rec : r.records) {
    if (rec.mode != mode && !run.empty()) {
      svg.Polyline(run, ModeColour(mode), 1.6 * ui);
      run = {run.back()};
    }
    mode = rec.mode;
    run.push_back(rec.estimated_pose.head<2>());
  }
  if (run.size() > 1) svg.Polyline(run, ModeColour(mode), 1.6 * ui);
  for (size_t k = 0; k < r.records.size(); k += 100) {
    if (r.records[k].has_attractor) {
      svg.Circle(r.records[k].attractor, 3.0 * ui, "#e377c2", 0.7);
    }
  }
  for (const auto& [id, p] : world.landmarks) {
    svg.Circle(p, 3.0 * ui, "#000000", 0.9);
  }
  for (size_t j = 0; j < r.feature_ids.size(); ++j) {
    const int o = 3 + 2 * static_cast<int>(j);
    const Eigen::Vector2d m = r.mean.segment<2>(o);
    svg.Circle(m, 2.5 * ui, "#ff7f0e");
    svg.CovarianceEllipse(m, r.covariance.block<2, 2>(o, o), 3.0, "#e6550d",
                          1.2 * ui);
  }
  svg.SetTitle(title,
               "coverage " + Fmt(r.coverage_pct, 1) + " %, trace(P_T)/rows " +
                   Fmt(r.final_trace_per_row, 5) + ", " +
                   std::to_string(r.features_found) + "/" +
                   std::to_string(world.landmarks.size()) + " features, " +
                   std::to_string(r.infeasible_stops) + " infeasible plans (" +
                   std::to_string(r.escape_moves) + " escapes)");
  svg.SetLegend({{"#9a9a9a", "true path", LegendSymbol::kDashedLine},
                 {"#1f77b4", "estimate (no mode)", LegendSymbol::kLine},
                 {"#2ca02c", "explore", LegendSymbol::kLine},
                 {"#d62728", "improve localisation", LegendSymbol::kLine},
                 {"#9467bd", "improve map", LegendSymbol::kLine},
                 {"#e377c2", "attractor (every 100 steps)", LegendSymbol::kDot},
                 {"#000000", "true feature", LegendSymbol::kDot},
                 {"#e6550d", "estimate, 3 sigma", LegendSymbol::kEllipse},
                 {"#9ecae1", "exploration point", LegendSymbol::kDot}});
  svg.EnableScaleBar();
  return svg.Write(path);
}

struct ThesisRow {
  std::string method;
  std::vector<double> coverage, steps, trace;  // per trial, steps -1 = N/A
  std::string printed_average;                 // the table's own "Average" row
};

// Table 4-2 as printed (6 trials each).
std::vector<ThesisRow> ThesisTable42() {
  return {
      {"MPC (3 steps) + Attractor",
       {100, 100, 100, 100, 100, 100},
       {1777, 1124, 1643, 1644, 1760, 1685},
       {0.0035, 0.0035, 0.0043, 0.0082, 0.0039, 0.0056},
       "| 100 | 1606 | 0.0048 |"},
      {"MPC (3 steps) without Attractor",
       {86, 91, 84, 80, 95, 92},
       {-1, -1, -1, -1, -1, -1},
       {0.0037, 0.0046, 0.0040, 0.0036, 0.0065, 0.0044},
       "| 88 | N/A | 0.0045 |"},
      {"MPC (1 step) + Attractor",
       {100, 100, 100, 100, 100, 100},
       {2760, 2460, 2195, 2621, 2594, 2370},
       {0.0081, 0.0092, 0.0066, 0.0043, 0.0072, 0.0088},
       "| 100 | 2500 | 0.0074 |"},
  };
}

}  // namespace

int ActiveCommand(int argc, char** argv) {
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
  if (argc > 1)
    return Fail(std::string("unexpected argument '") + argv[1] + "'", 2);
  if (FLAGS_out.empty()) return Fail("--out is required (see --help)", 2);
  if (FLAGS_world != "points") {
    return Fail("--world " + FLAGS_world + ": only points is implemented", 2);
  }
  ActiveEstimatorOptions estimator;
  estimator.name = FLAGS_estimator;
  std::string marg_spec = "none";
  if (estimator.name != "ekf" && estimator.name != "smoother") {
    return Fail("--estimator " + FLAGS_estimator + ": expected one of " +
                    ActiveEstimatorNames(),
                2);
  }
  {
    // `splam compare`'s default (lag:50) is not this command's: the active
    // smoother keeps every pose unless --marg says otherwise.
    const bool marg_given =
        !gflags::GetCommandLineFlagInfoOrDie("marg").is_default;
    if (marg_given && estimator.name != "smoother") {
      return Fail("--marg applies to --estimator smoother only", 2);
    }
    if (estimator.name == "smoother")
      marg_spec = marg_given ? FLAGS_marg : "full";
    Status m = ParseMarginalizationPolicy(
        marg_spec == "none" ? "full" : marg_spec, &estimator.marginalization);
    if (!m.ok()) return Fail("--marg: " + m.message(), 2);
    // The drift budget defaults to ActiveEstimatorOptions' own (tighter
    // than compare's).
    const Status w =
        ApplySmootherFlags(/*drift_if_default=*/false, &estimator.smoother);
    if (!w.ok()) return Fail(w.message(), 2);
  }
  if (FLAGS_preset.empty()) {
    return Fail("--preset is required: ch4-noise | ch4-attractor", 2);
  }
  ActivePreset preset;
  Status s = GetActivePreset(FLAGS_preset, &preset);
  if (!s.ok()) return Fail("--preset: " + s.message(), 2);
  if (FLAGS_noise_level < 0 ||
      FLAGS_noise_level >= static_cast<int>(preset.noise_levels.size())) {
    return Fail("--noise_level must be in [0, " +
                    std::to_string(preset.noise_levels.size() - 1) +
                    "] for preset " + preset.name,
                2);
  }
  auto is_default = [](const char* flag) {
    return gflags::GetCommandLineFlagInfoOrDie(flag).is_default;
  };
  // Set on the preset, so that the world's "visible at the start" features
  // are placed for the sensor the robot has.
  PointSensor& sensor = preset.planner_setup.slam.sensor;
  if (!is_default("sensor_range")) {
    if (!(FLAGS_sensor_range > sensor.min_range_m)) {  // also NaN
      return Fail("--sensor_range must be > " + Fmt(sensor.min_range_m, 2) +
                      " m (inf: no limit), got " + Fmt(FLAGS_sensor_range, 3),
                  2);
    }
    sensor.max_range_m = FLAGS_sensor_range;
  }
  if (!is_default("fov_half_deg")) {
    if (!(FLAGS_fov_half_deg > 0.0 && FLAGS_fov_half_deg <= 180.0)) {
      return Fail("--fov_half_deg must be in (0, 180], got " +
                      Fmt(FLAGS_fov_half_deg, 3),
                  2);
    }
    sensor.fov_half_angle_rad = FLAGS_fov_half_deg * kPi / 180.0;
  }
  const std::string planner = is_default("planner") ? "mpc" : FLAGS_planner;
  const int steps = is_default("steps") ? preset.steps : FLAGS_steps;
  const int trials = is_default("trials") ? 6 : FLAGS_trials;
  if (steps < 1 || trials < 1) return Fail("--steps and --trials >= 1", 2);
  ActivePlannerSetup setup = preset.planner_setup;
  setup.slam.motion_noise.sigma_v_mps =
      preset.noise_levels[FLAGS_noise_level](0);
  setup.slam.motion_noise.sigma_omega_radps =
      preset.noise_levels[FLAGS_noise_level](1);
  setup.slam.eets.horizon = FLAGS_horizon;
  if (!is_default("options")) setup.slam.num_options = FLAGS_options;
  setup.slam.eets.num_threads = is_default("threads") ? 1 : FLAGS_threads;
  setup.slam.eets.seed = static_cast<uint64_t>(FLAGS_seed);
  if (FLAGS_attractor_placement != "reachable" &&
      FLAGS_attractor_placement != "line") {
    return Fail("--attractor_placement must be reachable or line, got '" +
                    FLAGS_attractor_placement + "'",
                2);
  }
  setup.attractor.keep_reachable = FLAGS_attractor_placement == "reachable";
  setup.attractor.distance_m = FLAGS_attractor_distance;
  setup.attractor.thresholds.localise_robot = FLAGS_localise_threshold;
  setup.attractor.thresholds.localise_release =
      FLAGS_localise_release == -1 ? (estimator.name == "smoother" ? 0.5 : 1.0)
                                   : FLAGS_localise_release;
  setup.attractor.thresholds.map_feature = FLAGS_map_threshold;
  setup.attractor.thresholds.well_defined = FLAGS_well_defined;
  setup.attractor.thresholds.poorly_defined = FLAGS_poorly_defined;
  setup.attractor.explored_margin_sigma = FLAGS_explored_margin_sigma;
  setup.attractor.thresholds.stage_two_tour = FLAGS_stage_two_tour;
  setup.attractor.anchor_steps = FLAGS_anchor_steps;
  std::string error;
  if (!setup.slam.IsValid(&error)) {
    return Fail("--horizon/--options/--threads: " + error, 2);
  }
  if (!setup.attractor.IsValid(&error)) {
    return Fail(
        "--attractor_distance/--explored_margin_sigma/--localise_threshold/"
        "--localise_release/--map_threshold/--well_defined/"
        "--poorly_defined/--anchor_steps: " +
            error,
        2);
  }
  {
    std::unique_ptr<Planner> probe;
    s = ActiveSlamPlanners().Create(planner, setup, &probe);
    if (!s.ok()) return Fail("--planner: " + s.message(), 2);
  }
  std::error_code ec;
  std::filesystem::create_directories(FLAGS_out, ec);
  if (ec) return Fail("cannot create " + FLAGS_out + ": " + ec.message(), 1);
  const std::string label = planner + "(D=" + std::to_string(FLAGS_horizon) +
                            ", N=" + std::to_string(setup.slam.num_options) +
                            ")";

  std::vector<ActiveRunResult> results;
  std::vector<PlotSeries> coverage_series, trace_series;
  for (int k = 0; k < trials; ++k) {
    const uint32_t seed = static_cast<uint32_t>(FLAGS_seed + k);
    ActiveWorld world;
    s = MakeActiveWorld(preset, seed, &world);
    if (!s.ok()) {
      const bool narrowed =
          !is_default("sensor_range") || !is_default("fov_half_deg");
      return Fail("trial " + std::to_string(k) + ": " + s.message() +
                      (narrowed ? " (a wider --sensor_range / --fov_half_deg "
                                  "leaves more room for the start features)"
                                : ""),
                  1);
    }
    ActiveRunOptions o;
    o.setup = setup;
    o.setup.slam.seed = seed;
    o.planner = planner;
    o.steps = steps;
    o.seed = seed;
    o.estimator = estimator;
    ActiveRunResult r;
    s = RunActiveSlam(world, o, &r, [&](int, const ActiveStepRecord& rec) {
      if (FLAGS_progress && rec.step % 500 == 0) {
        std::cerr << "\rtrial " << k + 1 << "/" << trials << " step "
                  << rec.step << "/" << steps << std::flush;
      }
    });
    if (!s.ok())
      return Fail("trial " + std::to_string(k) + ": " + s.message(), 1);
    if (FLAGS_progress) {
      std::cerr << "\rtrial " << k + 1 << "/" << trials << ": coverage "
                << Fmt(r.coverage_pct, 1) << " %, full at "
                << r.steps_to_full_coverage << ", trace/rows "
                << Fmt(r.final_trace_per_row, 5) << " (error^2/rows "
                << Fmt(r.final_sq_error_per_row, 5) << "), pose NEES "
                << Fmt(r.mean_pose_nees, 2) << ", final NEES "
                << Fmt(r.final_nees, 1) << "/" << r.final_nees_dof << ", "
                << Fmt(r.ms_per_plan, 3) << " ms/plan, " << r.infeasible_stops
                << " stops (" << r.escape_moves << " escapes)\n";
    }
    const std::string base = FLAGS_out + "/trial_" + std::to_string(k);
    std::ostringstream csv;
    csv << "step,true_x,true_y,true_theta,est_x,est_y,est_theta,trace_per_row,"
           "pose_nees,coverage_pct,features,mode,attractor_x,attractor_y,"
           "reference_x,reference_y,plan_ms,stop_reason\n";
    csv.precision(9);
    for (const ActiveStepRecord& rec : r.records) {
      csv << rec.step << "," << rec.true_pose(0) << "," << rec.true_pose(1)
          << "," << rec.true_pose(2) << "," << rec.estimated_pose(0) << ","
          << rec.estimated_pose(1) << "," << rec.estimated_pose(2) << ","
          << rec.trace_per_row << ",";
      if (rec.pose_nees >= 0.0) csv << rec.pose_nees;
      csv << "," << rec.coverage_pct << "," << rec.features << "," << rec.mode
          << ",";
      if (rec.has_attractor) {
        csv << rec.attractor(0) << "," << rec.attractor(1) << ","
            << rec.reference(0) << "," << rec.reference(1);
      } else {
        csv << ",,,";
      }
      csv << "," << rec.plan_ms << "," << rec.stop_reason << "\n";
    }
    s = WriteTextFile(base + ".csv", csv.str(), "trial CSV");
    if (!s.ok()) return Fail(s.message(), 1);
    std::ostringstream modes;
    for (const ModeTransition& t : r.transitions) {
      modes << "step " << t.step << ": " << ActiveModeName(t.from) << " -> "
            << ActiveModeName(t.to) << " (" << t.reason << ")\n";
    }
    s = WriteTextFile(base + "_modes.txt", modes.str(), "mode log");
    if (!s.ok()) return Fail(s.message(), 1);
    s = WriteTrialSvg(base + ".svg", world, setup.slam, r,
                      preset.name + " " + label + ", trial " +
                          std::to_string(k) + " (seed " + std::to_string(seed) +
                          ")");
    if (!s.ok()) return Fail(s.message(), 1);
    PlotSeries series;
    series.label = "trial " + std::to_string(k);
    const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                             "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
    series.colour = colours[k % 8];
    for (size_t i = 0; i < r.records.size(); i += 10) {
      series.x.push_back(r.records[i].step);
      series.y.push_back(r.records[i].coverage_pct);
    }
    coverage_series.push_back(series);
    series.y.clear();
    for (size_t i = 0; i < r.records.size(); i += 10) {
      series.y.push_back(r.records[i].trace_per_row);
    }
    trace_series.push_back(std::move(series));
    results.push_back(std::move(r));
  }

  double coverage = 0, trace = 0, ms = 0, stops = 0, escapes = 0, found = 0,
         changes = 0;
  double sq_error = 0;
  double nees = 0;
  double full_sum = 0;
  int full_count = 0;
  // The rigid part of the final map's uncertainty (mean over the trials
  // where it is defined).
  double rigid_fraction = 0, rigid_theta_deg = 0, rigid_xy_m = 0;
  int rigid_count = 0;
  for (const ActiveRunResult& r : results) {
    RigidMapUncertainty u;
    if (ComputeRigidMapUncertainty(r.mean, r.covariance, &u).ok()) {
      rigid_fraction += u.fraction;
      rigid_theta_deg += u.sigma_theta_rad * 180.0 / kPi;
      rigid_xy_m += std::sqrt(
          0.5 * (u.sigma_x_m * u.sigma_x_m + u.sigma_y_m * u.sigma_y_m));
      ++rigid_count;
    }
  }
  if (rigid_count > 0) {
    rigid_fraction /= rigid_count;
    rigid_theta_deg /= rigid_count;
    rigid_xy_m /= rigid_count;
  } else {  // undefined (fewer than 2 features in every trial)
    rigid_fraction = rigid_theta_deg = rigid_xy_m = -1.0;
  }
  // The rotation about the start that the features seen from it fix (mean
  // over the trials that saw any), and the trace per row left if those
  // features were exact (mean over the trials where it is defined).
  double start_sigma0_deg = 0, start_sigma_deg = 0, start_trace = 0;
  int start_count = 0;
  double given_start = 0.0;
  int given_start_count = 0;
  for (const ActiveRunResult& r : results) {
    if (r.start_conditional_trace_per_row < 0.0) continue;
    given_start += r.start_conditional_trace_per_row;
    ++given_start_count;
  }
  given_start = given_start_count > 0 ? given_start / given_start_count : -1.0;
  for (const ActiveRunResult& r : results) {
    if (r.start_rotation_sigma0_rad < 0.0 || r.start_rotation_sigma_rad < 0.0) {
      continue;
    }
    start_sigma0_deg += r.start_rotation_sigma0_rad * 180.0 / kPi;
    start_sigma_deg += r.start_rotation_sigma_rad * 180.0 / kPi;
    start_trace += r.start_rotation_trace_per_row;
    ++start_count;
  }
  if (start_count > 0) {
    start_sigma0_deg /= start_count;
    start_sigma_deg /= start_count;
    start_trace /= start_count;
  } else {
    start_sigma0_deg = start_sigma_deg = start_trace = -1.0;
  }
  for (const ActiveRunResult& r : results) {
    coverage += r.coverage_pct / trials;
    trace += r.final_trace_per_row / trials;
    sq_error += r.final_sq_error_per_row / trials;
    ms += r.ms_per_plan / trials;
    stops += static_cast<double>(r.infeasible_stops) / trials;
    escapes += static_cast<double>(r.escape_moves) / trials;
    found += static_cast<double>(r.features_found) / trials;
    changes += static_cast<double>(r.transitions.size()) / trials;
    nees += r.mean_pose_nees / trials;
    if (r.steps_to_full_coverage >= 0) {
      full_sum += r.steps_to_full_coverage;
      ++full_count;
    }
  }
  const double full = full_count > 0 ? full_sum / full_count : -1.0;
  // Is the final trace honest? The trials' final state NEES summed over the
  // trials that have one is chi2 with the summed dof when the estimator is
  // consistent; report it per dof with the two-sided 95 % band.
  double final_nees = 0.0;
  int final_dof = 0, final_nees_trials = 0;
  for (const ActiveRunResult& r : results) {
    if (r.final_nees_dof <= 0) continue;
    final_nees += r.final_nees;
    final_dof += r.final_nees_dof;
    ++final_nees_trials;
  }
  double nees_ratio = -1.0, nees_lo = -1.0, nees_hi = -1.0;
  if (final_dof > 0) {
    nees_ratio = final_nees / final_dof;
    nees_lo = ChiSquareQuantile(0.025, final_dof) / final_dof;
    nees_hi = ChiSquareQuantile(0.975, final_dof) / final_dof;
  }
  std::ostringstream json;
  json << "{\n  \"preset\": " << JsonQuote(preset.name)
       << ",\n  \"planner\": " << JsonQuote(planner)
       << ",\n  \"horizon\": " << FLAGS_horizon
       << ",\n  \"options\": " << setup.slam.num_options
       << ",\n  \"estimator\": " << JsonQuote(FLAGS_estimator)
       << ",\n  \"marginalisation\": " << JsonQuote(marg_spec)
       << ",\n  \"trials\": " << trials << ",\n  \"steps\": " << steps
       << ",\n  \"seed\": " << FLAGS_seed << ",\n  \"sigma_v_mps\": "
       << JsonNumber(setup.slam.motion_noise.sigma_v_mps)
       << ",\n  \"sigma_omega_radps\": "
       << JsonNumber(setup.slam.motion_noise.sigma_omega_radps)
       << ",\n  \"sensor_range_m\": "
       << JsonNumber(setup.slam.sensor.max_range_m) << ",\n  \"fov_half_deg\": "
       << JsonNumber(setup.slam.sensor.fov_half_angle_rad * 180.0 / kPi)
       << ",\n  \"coverage_pct\": " << JsonNumber(coverage)
       << ",\n  \"steps_to_full_coverage\": " << JsonNumber(full)
       << ",\n  \"trials_with_full_coverage\": " << full_count
       << ",\n  \"trace_per_row\": " << JsonNumber(trace)
       << ",\n  \"final_sq_error_per_row\": " << JsonNumber(sq_error)
       << ",\n  \"ms_per_plan\": " << JsonNumber(ms)
       << ",\n  \"infeasible_stops\": " << JsonNumber(stops)
       << ",\n  \"escape_moves\": " << JsonNumber(escapes)
       << ",\n  \"localise_release\": "
       << JsonNumber(setup.attractor.thresholds.localise_release)
       << ",\n  \"features_found\": " << JsonNumber(found)
       << ",\n  \"pose_nees\": " << JsonNumber(nees)
       << ",\n  \"final_nees_trials\": " << final_nees_trials
       << ",\n  \"final_nees_dof\": " << final_dof
       << ",\n  \"final_nees_per_dof\": " << JsonNumber(nees_ratio)
       << ",\n  \"final_nees_per_dof_lo\": " << JsonNumber(nees_lo)
       << ",\n  \"final_nees_per_dof_hi\": " << JsonNumber(nees_hi)
       << ",\n  \"rigid_trials\": " << rigid_count
       << ",\n  \"rigid_fraction\": " << JsonNumber(rigid_fraction)
       << ",\n  \"rigid_rotation_sigma_deg\": " << JsonNumber(rigid_theta_deg)
       << ",\n  \"rigid_translation_sigma_m\": " << JsonNumber(rigid_xy_m)
       << ",\n  \"start_rotation_trials\": " << start_count
       << ",\n  \"start_rotation_sigma0_deg\": " << JsonNumber(start_sigma0_deg)
       << ",\n  \"start_rotation_sigma_deg\": " << JsonNumber(start_sigma_deg)
       << ",\n  \"start_rotation_trace_per_row\": " << JsonNumber(start_trace)
       << ",\n  \"start_conditional_trials\": " << given_start_count
       << ",\n  \"start_conditional_trace_per_row\": "
       << JsonNumber(given_start) << ",\n  \"well_defined\": "
       << JsonNumber(setup.attractor.thresholds.well_defined)
       << ",\n  \"poorly_defined\": "
       << JsonNumber(setup.attractor.thresholds.poorly_defined)
       << ",\n  \"localise_threshold\": "
       << JsonNumber(setup.attractor.thresholds.localise_robot)
       << ",\n  \"map_threshold\": "
       << JsonNumber(setup.attractor.thresholds.map_feature)
       << ",\n  \"mode_changes\": " << JsonNumber(changes) << "\n}\n";
  s = WriteTextFile(FLAGS_out + "/summary.json", json.str(), "summary");
  if (!s.ok()) return Fail(s.message(), 1);

  // The table in the thesis' layout, beside its numbers.
  std::ostringstream table;
  table << "# splam active --preset " << preset.name << " " << label << "\n\n";
  table << "Sensor: range "
        << (std::isfinite(setup.slam.sensor.max_range_m)
                ? Fmt(setup.slam.sensor.max_range_m, 2) + " m"
                : std::string("unlimited"))
        << ", field of view +-"
        << Fmt(setup.slam.sensor.fov_half_angle_rad * 180.0 / kPi, 1) << " deg"
        << (is_default("sensor_range") && is_default("fov_half_deg")
                ? std::string(" (the preset's).\n\n")
                : std::string(" (--sensor_range / --fov_half_deg).\n\n"));
  if (preset.name == "ch4-attractor") {
    table << "Table 4-2 layout: area covered (%), time steps to complete "
             "coverage, trace(P_T)/rows.\n\n";
    table << "| trial | splam coverage | splam steps | splam trace/rows | "
             "final NEES / dof | final error^2/rows |\n"
             "|---|---|---|---|---|---|\n";
    for (int k = 0; k < trials; ++k) {
      const ActiveRunResult& r = results[k];
      table << "| " << k << " | " << Fmt(r.coverage_pct, 1) << " | "
            << (r.steps_to_full_coverage < 0
                    ? std::string("N/A")
                    : std::to_string(r.steps_to_full_coverage))
            << " | " << Fmt(r.final_trace_per_row) << " | "
            << (r.final_nees_dof > 0 ? Fmt(r.final_nees, 1) + " / " +
                                           std::to_string(r.final_nees_dof)
                                     : std::string("N/A"))
            << " | " << Fmt(r.final_sq_error_per_row, 5) << " |\n";
    }
    table << "| average | " << Fmt(coverage, 1) << " | "
          << (full < 0 ? std::string("N/A") : Fmt(full, 0)) << " | "
          << Fmt(trace) << " | "
          << (final_dof > 0 ? Fmt(nees_ratio, 2) + " per dof (95 % band " +
                                  Fmt(nees_lo, 2) + "-" + Fmt(nees_hi, 2) + ")"
                            : std::string("N/A"))
          << " | " << Fmt(sq_error, 5)
          << " |\n\nThesis Table 4-2 (6 trials each):\n\n"
          << "| method | coverage | steps | trace/rows |\n|---|---|---|---|\n";
    for (const ThesisRow& row : ThesisTable42()) {
      table << "| " << row.method << " (per trial) |";
      for (size_t i = 0; i < row.coverage.size(); ++i) {
        table << " " << Fmt(row.coverage[i], 0) << "/"
              << (row.steps[i] < 0 ? std::string("N/A") : Fmt(row.steps[i], 0))
              << "/" << Fmt(row.trace[i]);
      }
      table << " | | |\n| " << row.method << " average " << row.printed_average
            << "\n";
    }
  } else {
    const double thesis[5][4] = {{0.0065, 0.0084, 0.0111, 0.0153},
                                 {0.0057, 0.0072, 0.0091, 0.0117},
                                 {0.0052, 0.0067, 0.0085, 0.0112},
                                 {0.0047, 0.0061, 0.0080, 0.0106},
                                 {0.0042, 0.0055, 0.0075, 0.0107}};
    const char* rows[5] = {"0 (fixed ctrl)", "1", "3", "5", "7"};
    table << "Table 4-1 layout: P_Trace = trace(P_T)/rows, noise level "
          << FLAGS_noise_level << " (sigma_v "
          << Fmt(setup.slam.motion_noise.sigma_v_mps, 2) << " m/s).\n\n"
          << "| trial | splam P_Trace |\n|---|---|\n";
    for (int k = 0; k < trials; ++k) {
      // Six decimals: with no sensor limits our traces are ~7e-4.
      table << "| " << k << " | " << Fmt(results[k].final_trace_per_row, 6)
            << " |\n";
    }
    table << "| average | " << Fmt(trace, 6) << " |\n\nThesis Table 4-1, this "
          << "noise column:\n\n| D | P_Trace |\n|---|---|\n";
    for (int i = 0; i < 5; ++i) {
      table << "| " << rows[i] << " | " << Fmt(thesis[i][FLAGS_noise_level])
            << " |\n";
    }
  }
  s = WriteTextFile(FLAGS_out + "/table.md", table.str(), "table");
  if (!s.ok()) return Fail(s.message(), 1);

  PlotOptions po;
  po.title = preset.name + " " + label + ": coverage over time";
  po.x_label = "step";
  po.y_label = "coverage [%]";
  po.y_min = 0;
  po.y_max = 100;
  s = WriteLinePlotSvg(FLAGS_out + "/coverage.svg", coverage_series, po);
  if (!s.ok()) return Fail(s.message(), 1);
  // trace/rows over time. It starts near 0 at the exactly known start and
  // peaks while exploring; the axis stops at 4x the largest final value (and
  // the thesis' line on ch4-attractor) so that the end, where the trials are
  // compared, is readable, and the peaks are drawn at the top edge.
  double final_max = 0.0;
  for (const ActiveRunResult& r : results) {
    final_max = std::max(final_max, r.final_trace_per_row);
  }
  if (preset.name == "ch4-attractor" && !trace_series.empty()) {
    PlotSeries thesis;
    thesis.label = "thesis Table 4-2 mean (0.0048)";
    thesis.colour = "#000000";
    thesis.dashed = true;
    thesis.x = {trace_series[0].x.front(), static_cast<double>(steps)};
    thesis.y = {0.0048, 0.0048};
    trace_series.push_back(std::move(thesis));
  }
  po.title = preset.name + " " + label + ": trace(P)/rows over time";
  po.y_label = "trace(P) / rows";
  po.y_min = 0;
  const double line = preset.name == "ch4-attractor" ? 0.0048 : 0.0;
  po.y_max = final_max > 0.0 ? 4.0 * std::max(final_max, line) : 0.0;
  s = WriteLinePlotSvg(FLAGS_out + "/trace.svg", trace_series, po);
  if (!s.ok()) return Fail(s.message(), 1);
  std::cout << "coverage " << Fmt(coverage, 1) << " %, full coverage at "
            << Fmt(full, 0) << " (" << full_count << "/" << trials
            << " trials), trace/rows " << Fmt(trace, 5) << ", " << Fmt(ms, 3)
            << " ms/plan, " << Fmt(stops, 1) << " stop-and-turns; wrote "
            << FLAGS_out << "\n";
  return 0;
}

}  // namespace splam
