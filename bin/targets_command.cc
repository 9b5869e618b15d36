// splam targets: receding-horizon multi-robot bearing-only target
// localisation trials (thesis chapter 3) with one or several planners.
#include <gflags/gflags.h>

#include <Eigen/LU>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "bin/commands.h"
#include "datasets/target_scenario.h"
#include "planning/target_mission.h"
#include "viz/json.h"
#include "viz/plot.h"
#include "viz/svg.h"
#include "viz/text_file.h"

DECLARE_string(out);     // defined with `splam solve`
DECLARE_int32(seed);     // defined with `splam consistency`
DECLARE_int32(steps);    // defined with `splam consistency` (default 30 here)
DECLARE_bool(progress);  // defined with `splam solve`
DEFINE_string(scenario, "2d", "2d (thesis 3.8.1) | uav (thesis 3.8.2)");
DEFINE_string(planner, "eets",
              "comma-separated planners: eets | eets+refine | decentralised | "
              "fixed, each optionally :N for N_omega (eets:9)");
DEFINE_int32(horizon, 3, "planning horizon D");
DEFINE_int32(options, 3, "control options N_omega per robot");
DEFINE_int32(trials, 10, "trials (trial k uses world and noise seed seed + k)");
DEFINE_int32(robots, 2, "robots");
DEFINE_int32(targets, 2, "targets (default 3 with --scenario uav)");
DEFINE_string(objective, "min_eig", "min_eig | trace | logdet");
DEFINE_int32(threads, 2, "EETS threads");
DEFINE_int32(max_doublings, -1,
             "how often EETS may double the hold when nothing gains "
             "(Fig 3-3); -1: 1 for 2d, 3 for uav (hold up to 8 s)");
DEFINE_string(eif, "default",
              "EIF linearisation: estimate (eq. 3.12) | statistical | "
              "default (estimate for 2d, statistical for uav)");
DEFINE_bool(negative_information, true,
            "uav: fuse the misses (a target the camera's footprint covered "
            "but did not detect; EIF ApplyMiss). false: detections only, "
            "the filter before 2026-12-17");
DEFINE_bool(clustered_start, false,
            "robots after the first start 1.5 m beside it, same heading");
DEFINE_string(compare, "",
              "comma-separated planners (as --planner) run on the first "
              "planner's beliefs at every step without driving the robots: "
              "the per-plan comparison of Table 3-1");

namespace splam {
namespace {

// No-go zones: grey, apart from every planner's trajectory colour.
constexpr const char* kNoGoColour = "#707070";

constexpr char kHelp[] =
    R"(splam targets - plan robot paths that localise bearing-only targets

usage:
  splam targets --out DIR [--scenario 2d|uav] [--planner eets[,eets+refine,...]]
                [--horizon 3] [--options 3] [--steps 30] [--trials 10]
                [--seed 1] [--robots 2] [--targets 2] [--objective min_eig]

Each trial is a random world (datasets/target_scenario.h) of thesis section
  2d   3.8.1: robots at 2 m/s, |omega| <= pi/6, bearing sensor +-pi/2 / 20 m /
       0.03 rad, no-go radius 2 m around the estimated targets, prior
       4 m x 1.5 m (1 sigma), 30 m x 30 m;
  uav  3.8.2: UAVs at 200 m, 250 m, ... altitude, 30 m/s, the control is the
       bank angle (|bank| <= pi/6, yaw rate -g tan(bank)/v), downward camera
       +-pi/12 whose footprint shifts with roll, azimuth + elevation with
       sigma = pi/36, 3 targets on the ground estimated in 3D (prior
       30 x 15 m horizontal, 15 m vertical, 1 sigma), no-go radius = 95 %
       ellipse major semi-axis + 30 m (shrinks as the targets become certain),
       600 m x 600 m.
At every step the planner picks controls from the EIF belief, the first is
applied (10 sub-steps), measurements of the true targets are fused by the EIF
(--eif: linearised at the estimate in 2d, statistically linearised for uav).
Planner names may carry :N to override --options (eets:9).
--compare runs more planners on exactly the beliefs the first planner sees
(they do not move the robots) and tabulates their predicted information
after D steps per plan, as Table 3-1 does.
Limits: targets are drawn at random at least 6 m (2d) or 100 m (uav) apart in
the central half of the area: 6 fit on 19 of seeds 1-20 in 2d (9 on none),
8 on seeds 1-10 for uav (11 on none); a world that cannot be drawn is an
error. A joint search (eets, eets+refine) of more than 2^20 joint controls
per step (N_omega^robots) or 2^32 leaves ((N_omega^robots)^D), or a robot's
tree over 1 GiB, is refused (planning/eets.h EetsLimits).

writes:
  DIR/summary.json   flat: mean_info (mean over trials of min_j min eig I_j at
                     the end), mean_ms_per_plan, mean_predictions_per_plan,
                     nogo_violations, true_nogo_violations, mean_nees, ... for
                     the first planner; the same keys suffixed _<planner> for
                     every planner
  DIR/table.txt      per-trial final information (ms per plan) per planner,
                     and with --compare the per-plan predicted information
                     (mean over the plans of a trial), Table 3-1 style
  DIR/trial_K.svg    trajectories, no-go zones, 95 % target ellipses
  DIR/info.svg       min eig of the information per step, mean over trials
)";

int Fail(const std::string& message, int code) {
  std::cerr << "splam targets: " << message << "\n";
  return code;
}

struct PlannerColumn {
  std::string label;  // as spelled
  std::string name;
  int options = 3;
  std::vector<TargetMissionResult> trials;
};

std::string Key(const std::string& label) {
  std::string k;
  for (char c : label)
    k += (std::isalnum(static_cast<unsigned char>(c)) ? c : '_');
  return k;
}

// What a trial picture shows of its world (horizontal plane).
struct TrialScene {
  std::vector<Eigen::Vector2d> truth, prior_means;
  std::vector<Eigen::Matrix2d> prior_covariances;
  /// > 0: a fixed no-go radius drawn around the true targets (2D); else the
  /// planner's zones around the estimates at the first and last plan (UAV).
  double fixed_nogo_radius_m = 0.0;
  std::string robot_word = "robot";
};

TrialScene SceneOf(const TargetScenario2d& s) {
  TrialScene scene;
  scene.truth = s.targets;
  scene.prior_means = s.prior_means;
  scene.prior_covariances = s.prior_covariances;
  scene.fixed_nogo_radius_m = s.nogo_radius_m;
  return scene;
}

TrialScene SceneOf(const TargetScenarioUav& s) {
  TrialScene scene;
  for (size_t j = 0; j < s.targets.size(); ++j) {
    scene.truth.push_back(s.targets[j].head<2>());
    scene.prior_means.push_back(s.prior_means[j].head<2>());
    scene.prior_covariances.push_back(
        s.prior_covariances[j].topLeftCorner<2, 2>());
  }
  scene.robot_word = "UAV";
  return scene;
}

std::vector<Eigen::Vector2d> Ring(const Eigen::Vector2d& c, double radius) {
  std::vector<Eigen::Vector2d> ring;
  for (int k = 0; k <= 72; ++k) {
    const double a = 2 * kPi * k / 72;
    ring.push_back(c + radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
  }
  return ring;
}

Status WriteTrialSvg(const std::string& path, const TrialScene& scene,
                     const std::vector<PlannerColumn>& columns, int trial) {
  double min_x = 1e300, min_y = 1e300, max_x = -1e300, max_y = -1e300;
  auto grow = [&](const Eigen::Vector2d& p) {
    min_x = std::min(min_x, p.x());
    min_y = std::min(min_y, p.y());
    max_x = std::max(max_x, p.x());
    max_y = std::max(max_y, p.y());
  };
  for (const auto& t : scene.truth) grow(t);
  for (const auto& c : columns) {
    for (const auto& traj : c.trials[trial].trajectories) {
      for (const auto& p : traj) grow(p.head<2>());
    }
  }
  const double margin = 0.05 * std::max(max_x - min_x, max_y - min_y) + 1.0;
  SvgCanvas svg(min_x - margin, min_y - margin, max_x + margin, max_y + margin,
                900);
  const double ui = svg.ui_scale();
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c",
                           "#9467bd", "#ff7f0e", "#8c564b"};
  const bool fixed_zones = scene.fixed_nogo_radius_m > 0.0;
  std::vector<LegendEntry> legend;
  for (size_t j = 0; j < scene.truth.size(); ++j) {
    svg.CovarianceEllipse(scene.prior_means[j], scene.prior_covariances[j],
                          2.4477, "#999", 1.0 * ui, 0.8);
  }
  if (!fixed_zones && !columns.empty()) {
    // The zones of the first plan (around the prior means).
    const TargetMissionResult& r = columns.front().trials[trial];
    for (size_t j = 0; j < r.first_nogo_radii.size(); ++j) {
      svg.Polyline(Ring(scene.prior_means[j], r.first_nogo_radii[j]),
                   kNoGoColour, 1.0 * ui, 0.6, true);
    }
  }
  for (size_t c = 0; c < columns.size(); ++c) {
    const TargetMissionResult& r = columns[c].trials[trial];
    const std::string colour = colours[c % 6];
    for (size_t a = 0; a < r.trajectories.size(); ++a) {
      std::vector<Eigen::Vector2d> pts;
      for (const auto& p : r.trajectories[a]) pts.push_back(p.head<2>());
      svg.Polyline(pts, colour, 1.6 * ui, 0.9, a % 2 == 1);
      svg.Circle(pts.front(), 4 * ui, colour);
    }
    for (size_t j = 0; j < r.final_means.size(); ++j) {
      const Eigen::Vector2d mean = r.final_means[j].head<2>();
      const Eigen::MatrixXd cov = r.final_information[j].inverse();
      svg.CovarianceEllipse(mean, cov.topLeftCorner<2, 2>(), 2.4477, colour,
                            1.2 * ui);
      svg.Circle(mean, 2 * ui, colour);
      if (!fixed_zones && c == 0 && j < r.last_nogo_radii.size()) {
        svg.Polyline(Ring(mean, r.last_nogo_radii[j]), kNoGoColour, 1.2 * ui,
                     0.9);
      }
    }
    legend.push_back({colour, columns[c].label, LegendSymbol::kLine});
  }
  for (const auto& t : scene.truth) {
    // Fixed zones are drawn around the truth (the planner uses the estimate's).
    if (fixed_zones) {
      svg.Polyline(Ring(t, scene.fixed_nogo_radius_m), kNoGoColour, 1.2 * ui,
                   0.9);
    }
    svg.Circle(t, 3.5 * ui, "#000");
  }
  legend.push_back({"#000", "true target", LegendSymbol::kDot});
  if (fixed_zones) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "no-go zone (%g m)",
                  scene.fixed_nogo_radius_m);
    legend.push_back({kNoGoColour, buf, LegendSymbol::kLine});
  } else {
    legend.push_back(
        {kNoGoColour,
         "no-go zone: first plan (dashed), last plan of " + columns[0].label,
         LegendSymbol::kLine});
  }
  legend.push_back({"#999", "prior 95 %", LegendSymbol::kEllipse});
  svg.SetTitle(
      "trial " + std::to_string(trial) + ": " +
          std::to_string(columns.front().trials[trial].trajectories.size()) +
          " " + scene.robot_word + "s, " + std::to_string(scene.truth.size()) +
          " targets",
      "top view; solid " + scene.robot_word + " 1, dashed " + scene.robot_word +
          " 2; ellipses: final 95 % (horizontal)");
  svg.SetLegend(legend);
  svg.EnableScaleBar();
  return svg.Write(path);
}

}  // namespace

int TargetsCommand(int argc, char** argv) {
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
  const bool uav = FLAGS_scenario == "uav";
  if (FLAGS_scenario != "2d" && !uav) {
    return Fail("--scenario " + FLAGS_scenario + ": expected 2d or uav", 2);
  }
  const int steps = gflags::GetCommandLineFlagInfoOrDie("steps").is_default
                        ? 30
                        : FLAGS_steps;
  const int num_targets =
      uav && gflags::GetCommandLineFlagInfoOrDie("targets").is_default
          ? 3
          : FLAGS_targets;
  if (FLAGS_clustered_start && uav) {
    return Fail("--clustered_start is for --scenario 2d", 2);
  }
  std::optional<EifLinearisation> eif_linearisation;
  if (FLAGS_eif == "estimate") {
    eif_linearisation = EifLinearisation::kAtEstimate;
  } else if (FLAGS_eif == "statistical") {
    eif_linearisation = EifLinearisation::kStatistical;
  } else if (FLAGS_eif != "default") {
    return Fail(
        "--eif " + FLAGS_eif + ": expected estimate, statistical or default",
        2);
  }
  if (steps < 1 || FLAGS_trials < 1 || FLAGS_robots < 1 || num_targets < 1 ||
      num_targets > BearingTargetModel::kMaxTargets) {
    return Fail("--steps, --trials, --robots >= 1 and --targets in [1, 16]", 2);
  }
  TargetPlanningSetup base;
  Status s = ParseObjective(FLAGS_objective, &base.objective);
  if (!s.ok()) return Fail("--objective: " + s.message(), 2);
  base.eets.horizon = FLAGS_horizon;
  base.eets.num_threads = FLAGS_threads;
  base.eets.max_doublings =
      FLAGS_max_doublings >= 0 ? FLAGS_max_doublings : (uav ? 3 : 1);
  base.eets.seed = static_cast<uint64_t>(FLAGS_seed);
  std::string error;
  if (!base.eets.IsValid(&error))
    return Fail("--horizon/--threads/--max_doublings: " + error, 2);
  auto parse = [&](const std::string& flag, const std::string& list,
                   std::vector<PlannerColumn>* out) -> Status {
    std::vector<std::string> items;
    const Status listed = SplitFlagList(flag, list, &items);
    if (!listed.ok()) return listed;
    for (const std::string& item : items) {
      PlannerColumn c;
      c.label = item;
      c.name = item;
      c.options = FLAGS_options;
      const size_t colon = item.find(':');
      if (colon != std::string::npos) {
        c.name = item.substr(0, colon);
        try {
          c.options = std::stoi(item.substr(colon + 1));
        } catch (...) {
          return Status::Error(flag + " " + item + ": expected NAME:N_OPTIONS");
        }
      }
      if (c.options < 1 || c.options > 1024) {
        return Status::Error(flag + " " + item +
                             ": N_omega must be in [1, 1024]");
      }
      std::unique_ptr<Planner> probe;
      TargetPlanningSetup probe_setup = base;
      probe_setup.robots.assign(1, BearingRobotSpec{});
      const Status created =
          TargetPlanners().Create(c.name, probe_setup, &probe);
      if (!created.ok()) return Status::Error(flag + ": " + created.message());
      probe_setup.robots[0].num_options = c.options;
      std::string too_large;
      if (!probe_setup.IsValid(&too_large)) {
        return Status::Error(flag + " " + item + " with --horizon " +
                             std::to_string(FLAGS_horizon) + ": " + too_large);
      }
      out->push_back(c);
    }
    return Status::Ok();
  };
  std::vector<PlannerColumn> columns, compare;
  s = parse("--planner", FLAGS_planner, &columns);
  if (!s.ok()) return Fail(s.message(), 2);
  s = parse("--compare", FLAGS_compare, &compare);
  if (!s.ok()) return Fail(s.message(), 2);
  if (columns.empty()) return Fail("--planner is empty", 2);
  TargetScenario2dOptions world;
  world.robots = FLAGS_robots;
  world.targets = num_targets;
  world.clustered_start = FLAGS_clustered_start;
  TargetScenarioUavOptions uav_world;
  uav_world.robots = FLAGS_robots;
  uav_world.targets = num_targets;
  std::vector<TargetScenario2d> scenarios;
  std::vector<TargetScenarioUav> uav_scenarios;
  std::vector<TrialScene> scenes;
  for (int k = 0; k < FLAGS_trials; ++k) {
    const uint64_t seed = static_cast<uint64_t>(FLAGS_seed + k);
    if (uav) {
      uav_scenarios.emplace_back();
      s = MakeTargetScenarioUav(uav_world, seed, &uav_scenarios.back());
      if (s.ok()) scenes.push_back(SceneOf(uav_scenarios.back()));
    } else {
      scenarios.emplace_back();
      s = MakeTargetScenario2d(world, seed, &scenarios.back());
      if (s.ok()) scenes.push_back(SceneOf(scenarios.back()));
    }
    if (!s.ok()) {
      const bool targets = s.message().find("no room") != std::string::npos;
      return Fail(
          "trial " + std::to_string(k) + " (seed " + std::to_string(seed) +
              "): " + s.message() +
              (targets ? "; use fewer --targets" : "; use fewer --robots"),
          2);
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(FLAGS_out, ec);
  if (ec) return Fail("cannot create " + FLAGS_out + ": " + ec.message(), 1);
  const int total = FLAGS_trials * static_cast<int>(columns.size());
  int done = 0;
  for (PlannerColumn& c : columns) {
    for (int k = 0; k < FLAGS_trials; ++k) {
      TargetMissionOptions options;
      options.planner = c.name;
      options.steps = steps;
      options.num_options = c.options;
      options.setup = base;
      options.seed = static_cast<uint64_t>(FLAGS_seed + k) * 7919u + 13u;
      options.eif_linearisation = eif_linearisation;
      options.negative_information = FLAGS_negative_information;
      if (&c == &columns.front()) {
        for (const PlannerColumn& x : compare) {
          options.shadow_planners.emplace_back(x.name, x.options);
        }
      }
      if (FLAGS_progress) {
        options.progress = [&](int step, int n) {
          if (step % 5 != 0 && step != n) return;
          std::fprintf(stderr, "\r%-16s trial %d/%d step %d/%d   (%d/%d runs)",
                       c.label.c_str(), k + 1, FLAGS_trials, step, n, done,
                       total);
        };
      }
      TargetMissionResult r;
      s = uav ? RunTargetMission(uav_scenarios[k], options, &r)
              : RunTargetMission(scenarios[k], options, &r);
      if (!s.ok()) {
        return Fail(
            c.label + " trial " + std::to_string(k) + ": " + s.message(), 1);
      }
      c.trials.push_back(std::move(r));
      ++done;
    }
  }
  if (FLAGS_progress) std::fprintf(stderr, "\n");

  JsonObject json;
  json.Set("scenario", FLAGS_scenario);
  json.Set("negative_information", FLAGS_negative_information);
  json.Set("trials", FLAGS_trials);
  json.Set("steps", steps);
  json.Set("horizon", FLAGS_horizon);
  json.Set("max_doublings", base.eets.max_doublings);
  json.Set("options", FLAGS_options);
  json.Set("seed", FLAGS_seed);
  json.Set("robots", FLAGS_robots);
  json.Set("targets", num_targets);
  json.Set("objective", FLAGS_objective);
  json.Set("planners", FLAGS_planner);
  std::ostringstream table;
  table << "min_j min eig(I_j) after " << steps
        << " steps (ms per plan), D = " << FLAGS_horizon << ", " << FLAGS_robots
        << (uav ? " UAVs, " : " robots, ") << num_targets << " targets\n";
  table << "trial";
  for (const auto& c : columns) {
    char buf[64];
    std::snprintf(buf, sizeof buf, " | %22s", c.label.c_str());
    table << buf;
  }
  table << "\n";
  for (int k = 0; k < FLAGS_trials; ++k) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%5d", k + 1);
    table << buf;
    for (const auto& c : columns) {
      const auto& r = c.trials[k];
      std::snprintf(buf, sizeof buf, " | %12.4f (%7.3f)", r.final_info,
                    r.total_plan_ms / std::max(1, r.plans));
      table << buf;
    }
    table << "\n";
  }
  std::vector<PlotSeries> series;
  const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c",
                           "#9467bd", "#ff7f0e", "#8c564b"};
  std::ostringstream means;
  means << " mean";
  double first_mean = 0.0;
  for (size_t ci = 0; ci < columns.size(); ++ci) {
    const PlannerColumn& c = columns[ci];
    double info = 0, ms = 0, predictions = 0, nees = 0, refine_gain = 0;
    int64_t violations = 0, true_violations = 0, plans = 0, refined = 0;
    int64_t misses_fused = 0, misses_rejected = 0;
    int64_t stops[4] = {0, 0, 0, 0};
    std::vector<double> per_step(steps + 1, 0.0);
    for (const auto& r : c.trials) {
      info += r.final_info;
      ms += r.total_plan_ms;
      predictions += static_cast<double>(r.total_predictions);
      plans += r.plans;
      nees += r.final_nees;
      violations += r.nogo_violations;
      true_violations += r.true_nogo_violations;
      refined += r.refined_plans;
      misses_fused += r.misses_fused;
      misses_rejected += r.misses_rejected;
      refine_gain += r.refine_relative_gain_sum;
      for (int i = 0; i < 4; ++i) stops[i] += r.stops[i];
      for (int i = 0; i <= steps; ++i) per_step[i] += r.info_per_step[i];
    }
    const double n = FLAGS_trials;
    info /= n;
    if (ci == 0) first_mean = info;
    char buf[64];
    std::snprintf(buf, sizeof buf, " | %12.4f (%7.3f)", info,
                  ms / std::max<int64_t>(1, plans));
    means << buf;
    PlotSeries p;
    p.label = c.label;
    p.colour = colours[ci % 6];
    for (int i = 0; i <= steps; ++i) {
      p.x.push_back(i);
      p.y.push_back(per_step[i] / n);
    }
    series.push_back(p);
    const std::vector<std::string> suffixes =
        ci == 0 ? std::vector<std::string>{"", "_" + Key(c.label)}
                : std::vector<std::string>{"_" + Key(c.label)};
    for (const std::string& sfx : suffixes) {
      json.Set("mean_info" + sfx, info);
      json.Set("mean_ms_per_plan" + sfx, ms / std::max<int64_t>(1, plans));
      json.Set("mean_predictions_per_plan" + sfx,
               predictions / std::max<int64_t>(1, plans));
      json.Set("nogo_violations" + sfx, violations);
      json.Set("true_nogo_violations" + sfx, true_violations);
      json.Set("mean_nees" + sfx, nees / n);
      json.Set("misses_fused" + sfx, misses_fused);
      json.Set("misses_rejected" + sfx, misses_rejected);
      json.Set("info_ratio_vs_first" + sfx, info / first_mean);
      json.Set("plans_searched" + sfx, stops[0]);
      json.Set("plans_horizon_doubled" + sfx, stops[1]);
      json.Set("plans_random_feasible" + sfx, stops[2]);
      json.Set("plans_no_feasible" + sfx, stops[3]);
      json.Set("refined_plans" + sfx, refined);
      json.Set("mean_refine_relative_gain" + sfx,
               refined > 0 ? refine_gain / refined : 0.0);
    }
  }
  table << means.str() << "\n";
  if (columns.size() > 1) {
    table << "ratio to " << columns[0].label << ":";
    for (const auto& c : columns) {
      double info = 0;
      for (const auto& r : c.trials) info += r.final_info;
      char buf[64];
      std::snprintf(buf, sizeof buf, "  %s %.1f %%", c.label.c_str(),
                    100.0 * info / FLAGS_trials / first_mean);
      table << buf;
    }
    table << "\n";
  }
  if (!compare.empty()) {
    const PlannerColumn& c0 = columns.front();
    table << "\nper plan, on the beliefs of " << c0.label
          << ": predicted min_j min eig(I_j) after D = " << FLAGS_horizon
          << " steps, mean over the plans of a trial (ms per plan)\n";
    table << "trial";
    char buf[80];
    std::snprintf(buf, sizeof buf, " | %22s", c0.label.c_str());
    table << buf;
    for (const auto& x : compare) {
      std::snprintf(buf, sizeof buf, " | %22s", x.label.c_str());
      table << buf;
    }
    table << "\n";
    std::vector<double> total(compare.size() + 1, 0.0);
    double root_total = 0.0;
    std::vector<double> total_ms(compare.size() + 1, 0.0);
    std::vector<double> total_pred(compare.size() + 1, 0.0);
    double plans = 0;
    for (int k = 0; k < FLAGS_trials; ++k) {
      const auto& r = c0.trials[k];
      const double n = std::max(1, r.plans);
      plans += r.plans;
      std::snprintf(buf, sizeof buf, "%5d | %12.4f (%7.3f)", k + 1,
                    r.predicted_value_sum / n, r.total_plan_ms / n);
      table << buf;
      total[0] += r.predicted_value_sum;
      root_total += r.root_value_sum;
      total_ms[0] += r.total_plan_ms;
      total_pred[0] += static_cast<double>(r.total_predictions);
      for (size_t x = 0; x < compare.size(); ++x) {
        std::snprintf(buf, sizeof buf, " | %12.4f (%7.3f)",
                      r.shadow_value_sum[x] / n, r.shadow_ms_sum[x] / n);
        table << buf;
        total[x + 1] += r.shadow_value_sum[x];
        total_ms[x + 1] += r.shadow_ms_sum[x];
        total_pred[x + 1] += static_cast<double>(r.shadow_predictions_sum[x]);
      }
      table << "\n";
    }
    table << "ratio of summed predicted information (gain within the "
             "horizon) to "
          << c0.label << ":";
    for (size_t x = 0; x < compare.size(); ++x) {
      const double ratio = total[x + 1] / total[0];
      const double gain_ratio =
          (total[x + 1] - root_total) / (total[0] - root_total);
      std::snprintf(buf, sizeof buf, "  %s %.2f %% (%.1f %%, %.1fx time)",
                    compare[x].label.c_str(), 100.0 * ratio, 100.0 * gain_ratio,
                    total_ms[x + 1] / std::max(1e-12, total_ms[0]));
      table << buf;
      const std::string key = Key(compare[x].label);
      json.Set("plan_value_ratio_" + key, ratio);
      json.Set("plan_gain_ratio_" + key, gain_ratio);
      json.Set("plan_ms_" + key, total_ms[x + 1] / std::max(1.0, plans));
      json.Set("plan_predictions_" + key,
               total_pred[x + 1] / std::max(1.0, plans));
    }
    json.Set("plan_value_mean", total[0] / std::max(1.0, plans));
    table << "\n";
  }
  std::cout << table.str();
  s = WriteTextFile(FLAGS_out + "/table.txt", table.str(), "table");
  if (!s.ok()) return Fail(s.message(), 1);
  s = json.Write(FLAGS_out + "/summary.json");
  if (!s.ok()) return Fail(s.message(), 1);
  PlotOptions plot;
  plot.title = "target information per step (mean of " +
               std::to_string(FLAGS_trials) + " trials)";
  plot.x_label = "step";
  plot.y_label = "min_j min eig(I_j) [1/m^2]";
  s = WriteLinePlotSvg(FLAGS_out + "/info.svg", series, plot);
  if (!s.ok()) return Fail(s.message(), 1);
  for (int k = 0; k < FLAGS_trials; ++k) {
    s = WriteTrialSvg(FLAGS_out + "/trial_" + std::to_string(k) + ".svg",
                      scenes[k], columns, k);
    if (!s.ok()) return Fail(s.message(), 1);
  }
  std::cerr << "wrote " << FLAGS_out
            << "/{summary.json,table.txt,info.svg,trial_*.svg}\n";
  return 0;
}

}  // namespace splam
