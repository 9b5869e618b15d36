// splam compare: EKF-SLAM versus full and marginalised smoothing on the same
// input (seeded simulations or real data), side by side.
#include <gflags/gflags.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bin/commands.h"
#include "datasets/dlr_reader.h"
#include "datasets/format.h"
#include "datasets/line_world_simulator.h"
#include "datasets/mrclam_reader.h"
#include "datasets/point_world_simulator.h"
#include "datasets/simulated_controls.h"
#include "factors/angle.h"
#include "solvers/estimator_comparison.h"
#include "viz/json.h"
#include "viz/plot.h"
#include "viz/svg.h"

DECLARE_string(input);  // defined with `splam solve`
DECLARE_string(out);
DECLARE_int32(runs);  // defined with `splam consistency`
DECLARE_int32(seed);
DEFINE_string(preset, "",
              "simulated scenario: points | thesis-lines (see --help)");
DEFINE_int32(compare_steps, 0,
             "controls per simulated run (0: the preset's own length)");
DEFINE_string(marg, "lag:50",
              "policy of the marginalised smoother: lag:K | every:K | "
              "opportunistic[:SIGMA_M], each optionally +landmarks (also "
              "marginalise landmarks no kept pose sees: bounded state)");
DEFINE_string(association, "known",
              "data association of every estimator: known (the input's "
              "landmark ids) | nn (nearest neighbour inside the 99.99 % "
              "chi-square gate, exclusive per scan; the smoothers gate with "
              "their marginal covariance of the pose and the landmarks)");
DEFINE_string(estimators, "ekf,smoother,smoother_marg",
              "comma-separated subset of ekf, smoother, smoother_marg");
DEFINE_double(odometry_noise_scale, 1.0,
              "presets: multiply the control noise sigma_v, sigma_omega (the "
              "simulator draws and the estimators are told the same)");
DEFINE_double(max_seconds, 0.0,
              "MRCLAM: process only the first seconds of each robot (0: all)");
DEFINE_int32(window_poses, 15,
             "smoothers: recent poses re-optimised per step (SmootherOptions::"
             "window_poses)");
DEFINE_string(incremental_solver, "builtin",
              "smoothers: builtin (Ceres' Levenberg-Marquardt rules on dense "
              "normal equations for small windows) | ceres "
              "(SmootherOptions::incremental_solver)");
DEFINE_int32(max_window_landmarks, 0,
             "smoothers: landmarks a window frees besides those the new "
             "factors touch (SmootherOptions::max_window_landmarks; 0: all)");
DEFINE_int32(window_iterations, 10,
             "smoothers: Levenberg-Marquardt iterations per window solve");
DEFINE_double(drift_tolerance, 1.0,
              "smoothers: full solve once the accepted windows' boundary "
              "decreases sum past this (SmootherOptions::drift_tolerance; 0: "
              "never)");
DEFINE_int32(pose_every, 0,
             "thesis-lines: a graph pose every N steps between the laser "
             "updates too (0: poses only at updates, eq. 5.40; 1: the thesis' "
             "Fig 5-5, the estimate at every step)");
DEFINE_bool(nees, true,
            "compute per-step pose covariances (NEES); off for speed on real "
            "data without ground truth");

namespace splam {
namespace {

constexpr char kHelp[] =
    R"(splam compare - EKF-SLAM versus full and marginalised smoothing

usage:
  splam compare --preset NAME [--runs N] [--seed S] --out DIR
  splam compare --input FILE --out DIR

inputs:
  --preset points        point world (datasets/point_world_simulator: 30 landmarks,
                         20 m x 20 m, range-bearing sensor, known association),
                         1000 controls, a pose every 5; N seeded runs (seed S + i)
  --preset thesis-lines  the thesis' EKF scenario (5.4.6, Fig 5-5..5-9): walls as
                         line features (alpha, d) in a 24 m x 16 m office
                         (datasets/line_world_simulator), 1000 steps of 0.055 s,
                         a laser update every 50 steps, stationary for the first
                         two updates, then 0.5 m/s and pi/36 rad/s; known
                         association; line covariance from the 361-beam fit
                         (sigma_r = 0.02 m, eq. 5.12-5.18)
  --input FOLDER         an MRCLAM dataset folder (UTIAS MRCLAM, e.g.
                         ../shared/datasets/mrclam_dataset6): robots 1-5, each its
                         own single-robot run from its Vicon start pose, known
                         association by barcode, NEES and RMSE against Vicon;
                         noise estimated once from the data against Vicon
                         (datasets/mrclam_reader.h EstimateMrclamNoise)
  --input FILE           a Victoria Park / g2o / DLR Spatial Cognition (.circles) file with odometry and landmark
                         edges only (no loop-closure edges: an EKF cannot use
                         them). No ground truth: the reference is the batch
                         optimum (the full smoother's final solve).

Each estimator processes the input step by step; after every step its ONLINE
estimate of the newest pose is compared with the reference:
  ekf            EKF-SLAM (solvers/ekf), per-control prediction on simulations
  smoother       incremental smoothing, nothing marginalised
  smoother_marg  incremental smoothing with --marg (default lag:50; add
                 +landmarks to bound the state on a growing map)
NEES (simulation) is e^T P^-1 e of the newest pose against the truth, averaged
over the runs per step; with N runs the two-sided 95 % bounds of that average
are chi2(0.025, 3N)/N and chi2(0.975, 3N)/N. ANEES is the mean over all steps
and runs. Times are wall-clock per step (the smoothers' covariance recovery
for NEES is not counted; the EKF's covariance is part of its step).

writes:
  DIR/<estimator>.csv   per step: mean NEES, position / heading RMSE over runs,
                        mean ms, state size, run 0's estimate and reference
  DIR/nees.svg          NEES per step with the 95 % bounds
  DIR/time.svg          milliseconds per step
  DIR/map.svg           run 0: reference and online trajectories, landmarks
  DIR/summary.json      E_anees, E_rmse_m, E_rmse_heading_rad, E_ms_per_step,
                        E_p99_ms, E_anees_updates (with --pose_every: NEES
                        at the laser-update steps only), E_peak_memory_mb
                        (resident memory above the process' at the
                        estimator's start, largest over runs)
                        for E in ekf, smoother, smoother_marg; anees_low,
                        anees_high, runs, steps, peak_rss_mb (the process)
)";

int Fail(const std::string& message, int code) {
  std::cerr << "splam compare: " << message << "\n";
  return code;
}

// One input sequence with its reference.
struct Trial {
  std::string name;
  Graph graph;
  std::vector<std::vector<UnicycleControl>> controls;  // empty: use odometry
  std::vector<Eigen::Vector3d> reference;  // per graph pose; empty: optimum
  bool reference_is_truth = false;
  std::map<LandmarkId, Eigen::Vector2d> true_landmarks;
  std::vector<WallSegment> walls;  // line worlds: drawn on the map
  EkfOptions ekf;
  // Per graph pose: true where the pose has a landmark observation (an
  // update step; Fig 5-6 shows the estimate only there). Empty: every pose.
  std::vector<bool> update_pose;
};

std::vector<bool> PosesWithObservations(const Graph& graph) {
  std::map<PoseId, size_t> index;
  for (size_t i = 0; i < graph.poses.size(); ++i) index[graph.poses[i].id] = i;
  std::vector<bool> out(graph.poses.size(), false);
  for (const Edge& e : graph.edges) {
    if (e.kind == EdgeKind::kRelativePose) continue;
    auto it = index.find(e.pose);
    if (it != index.end()) out[it->second] = true;
  }
  return out;
}

// Per-estimator accumulators over trials, per step index.
struct Aggregate {
  std::string name;
  std::vector<double> nees_sum, pos_sq_sum, head_sq_sum, ms_sum, dim_sum;
  std::vector<int> nees_count, count;
  std::vector<double> all_ms;
  double nees_total = 0, pos_sq_total = 0, head_sq_total = 0;
  long nees_samples = 0, samples = 0, nees_failures = 0;
  // NEES at update steps only (Trial::update_pose).
  double update_nees_total = 0;
  long update_nees_samples = 0;
  double seconds = 0;
  long marginalised_landmarks = 0, restarted_landmarks = 0;  // over runs
  SmootherAssociationStats association;  // smoothers with --association nn
  double peak_memory_mb = 0;  // the largest over runs (NaN: not measurable)
  EstimatorTrace first;       // trial 0's trace (for pictures)
  bool has_first = false;

  void Grow(size_t n) {
    if (nees_sum.size() >= n) return;
    for (auto* v : {&nees_sum, &pos_sq_sum, &head_sq_sum, &ms_sum, &dim_sum}) {
      v->resize(n, 0.0);
    }
    nees_count.resize(n, 0);
    count.resize(n, 0);
  }
};

void Accumulate(const Trial& trial, const std::vector<Eigen::Vector3d>& ref,
                const EstimatorTrace& t, Aggregate* a) {
  const size_t n = t.pose.size();
  a->Grow(n);
  a->seconds += t.seconds;
  a->marginalised_landmarks += t.marginalised_landmarks;
  a->restarted_landmarks += t.restarted_landmarks;
  a->association.observations += t.association.observations;
  a->association.associated += t.association.associated;
  a->association.created += t.association.created;
  a->association.dropped += t.association.dropped;
  a->peak_memory_mb = std::isnan(t.peak_memory_mb)
                          ? t.peak_memory_mb
                          : std::max(a->peak_memory_mb, t.peak_memory_mb);
  for (size_t k = 0; k < n; ++k) {
    a->ms_sum[k] += t.step_ms[k];
    a->all_ms.push_back(t.step_ms[k]);
    a->dim_sum[k] += t.state_dim[k];
    ++a->count[k];
    if (k == 0 || !ref[k].allFinite()) continue;  // shared start; no Vicon
    const Eigen::Vector3d e = t.pose[k] - ref[k];
    const double pos_sq = e.head<2>().squaredNorm();
    const double head_sq = std::pow(WrapAngle(e(2)), 2);
    a->pos_sq_sum[k] += pos_sq;
    a->head_sq_sum[k] += head_sq;
    a->pos_sq_total += pos_sq;
    a->head_sq_total += head_sq;
    ++a->samples;
    if (trial.reference_is_truth && !t.covariance.empty()) {
      const double nees = PoseNees(t.pose[k], t.covariance[k], ref[k]);
      if (std::isfinite(nees)) {
        a->nees_sum[k] += nees;
        ++a->nees_count[k];
        a->nees_total += nees;
        ++a->nees_samples;
        if (k < trial.update_pose.size() && trial.update_pose[k]) {
          a->update_nees_total += nees;
          ++a->update_nees_samples;
        }
      } else {
        ++a->nees_failures;
      }
    }
  }
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

Status MakePointTrials(int runs, int seed, int steps,
                       std::vector<Trial>* trials) {
  PointWorldOptions world;
  if (steps > 0) world.steps = steps;
  world.sigma_v_mps *= FLAGS_odometry_noise_scale;
  world.sigma_omega_radps *= FLAGS_odometry_noise_scale;
  for (int r = 0; r < runs; ++r) {
    PointWorldRun sim;
    Status s = SimulatePointWorld(world, static_cast<uint32_t>(seed + r), &sim);
    if (!s.ok()) return s;
    Trial t;
    t.name = "points seed " + std::to_string(seed + r);
    t.graph = std::move(sim.graph);
    t.controls = ControlsPerPose(sim.measured_controls, sim.pose_steps);
    t.reference = sim.true_poses;
    t.reference_is_truth = true;
    t.true_landmarks = sim.true_landmarks;
    t.ekf.motion_noise = world.OdometryNoise();
    trials->push_back(std::move(t));
  }
  return Status::Ok();
}

Status MakeLineTrials(int runs, int seed, int steps,
                      std::vector<Trial>* trials) {
  LineWorldOptions world;
  if (steps > 0) world.steps = steps;
  world.pose_every_steps = FLAGS_pose_every;
  world.sigma_v_mps *= FLAGS_odometry_noise_scale;
  world.sigma_omega_radps *= FLAGS_odometry_noise_scale;
  for (int r = 0; r < runs; ++r) {
    LineWorldRun sim;
    Status s = SimulateLineWorld(world, static_cast<uint32_t>(seed + r), &sim);
    if (!s.ok()) return s;
    Trial t;
    t.name = "thesis-lines seed " + std::to_string(seed + r);
    t.graph = std::move(sim.graph);
    t.controls = ControlsPerPose(sim.measured_controls, sim.pose_steps);
    t.reference = sim.true_poses;
    t.reference_is_truth = true;
    t.walls = sim.walls;
    t.ekf.motion_noise = world.OdometryNoise();
    if (FLAGS_pose_every > 0) t.update_pose = PosesWithObservations(t.graph);
    trials->push_back(std::move(t));
  }
  return Status::Ok();
}

// MRCLAM: every robot is its own single-robot SLAM run against Vicon. The
// noise parameters are estimated ONCE from the data against Vicon
// (EstimateMrclamNoise) and given to every estimator alike.
Status MakeMrclamTrials(const std::string& folder, double max_seconds,
                        std::vector<Trial>* trials, JsonObject* json) {
  MrclamDataset data;
  Status s = ReadMrclam(folder, &data);
  if (!s.ok()) return s;
  MrclamNoiseEstimate noise;
  s = EstimateMrclamNoise(data, 1.0, &noise);
  if (!s.ok()) return s;
  std::printf(
      "MRCLAM noise estimated against Vicon (same for every estimator): "
      "sigma_v %.4f m/s, sigma_omega %.4f rad/s (%d windows of 1 s); "
      "sigma_range %.4f m, sigma_bearing %.4f rad (RMS of %d residuals; "
      "1.4826 MAD: %.4f m, %.4f rad)\n",
      noise.sigma_v_mps, noise.sigma_omega_radps, noise.odometry_windows,
      noise.sigma_range_m, noise.sigma_bearing_rad, noise.measurements,
      noise.mad_sigma_range_m, noise.mad_sigma_bearing_rad);
  json->Set("mrclam_sigma_v_mps", noise.sigma_v_mps);
  json->Set("mrclam_sigma_omega_radps", noise.sigma_omega_radps);
  json->Set("mrclam_sigma_range_m", noise.sigma_range_m);
  json->Set("mrclam_sigma_bearing_rad", noise.sigma_bearing_rad);
  MrclamRunOptions options;
  options.odometry_noise.sigma_v_mps = noise.sigma_v_mps;
  options.odometry_noise.sigma_omega_radps = noise.sigma_omega_radps;
  options.sigma_range_m = noise.sigma_range_m;
  options.sigma_bearing_rad = noise.sigma_bearing_rad;
  options.max_seconds = max_seconds;
  for (size_t r = 0; r < data.robots.size(); ++r) {
    MrclamRun run;
    s = MrclamRobotRun(data, static_cast<int>(r), options, &run);
    if (!s.ok()) return s;
    Trial t;
    t.name = "MRCLAM robot " + std::to_string(data.robots[r].robot);
    t.graph = std::move(run.graph);
    t.controls = std::move(run.controls);
    t.reference = std::move(run.reference);
    t.reference_is_truth = true;
    for (const auto& [subject, p] : data.landmarks)
      t.true_landmarks[subject] = p;
    t.ekf.motion_noise = options.odometry_noise;
    trials->push_back(std::move(t));
  }
  return Status::Ok();
}

Status MakeFileTrial(const std::string& path, std::vector<Trial>* trials) {
  Trial t;
  Status s;
  if (LooksLikeDlrSpatialCognition(path)) {
    DlrReadReport report;
    s = ReadDlrSpatialCognition(path, &t.graph, &report);
    if (s.ok()) {
      std::printf(
          "DLR: %d steps, %d observations; dropped %d unassociated (ID -1); "
          "%d with several IDs (first used)\n",
          report.steps, report.observations, report.unassociated_dropped,
          report.multiple_ids);
    }
  } else {
    s = ReadDataset(path, nullptr, &t.graph);
  }
  if (!s.ok()) return s;
  if (t.graph.poses.empty()) return Status::Error(path + ": no poses");
  // The EKF and the smoothers start at the first pose; without a value in
  // the file that is the origin (the gauge every estimator shares).
  t.graph.poses[0].has_initial = true;
  t.name = path;
  trials->push_back(std::move(t));
  return Status::Ok();
}

void WriteCsv(const std::string& path, const Aggregate& a,
              const std::vector<Eigen::Vector3d>& ref0) {
  std::ofstream out(path);
  out << "step,nees_mean,nees_count,position_rmse_m,heading_rmse_rad,ms_mean,"
         "state_dim_mean,x0,y0,theta0,ref_x0,ref_y0,ref_theta0\n";
  for (size_t k = 0; k < a.count.size(); ++k) {
    const int c = a.count[k];
    char line[512];
    const Eigen::Vector3d p = k < a.first.pose.size()
                                  ? a.first.pose[k]
                                  : Eigen::Vector3d::Constant(NAN);
    const Eigen::Vector3d r =
        k < ref0.size() ? ref0[k] : Eigen::Vector3d::Constant(NAN);
    std::snprintf(
        line, sizeof(line),
        "%zu,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", k,
        a.nees_count[k] > 0 ? a.nees_sum[k] / a.nees_count[k] : NAN,
        a.nees_count[k], k > 0 ? std::sqrt(a.pos_sq_sum[k] / c) : 0.0,
        k > 0 ? std::sqrt(a.head_sq_sum[k] / c) : 0.0, a.ms_sum[k] / c,
        a.dim_sum[k] / c, p(0), p(1), p(2), r(0), r(1), r(2));
    out << line;
  }
}

const char* Colour(const std::string& name) {
  if (name == "ekf") return "#d62728";
  if (name == "smoother") return "#1f77b4";
  return "#2ca02c";
}

Status WriteMap(const std::string& path, const Trial& trial,
                const std::vector<Eigen::Vector3d>& ref,
                const std::vector<Aggregate>& aggs) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  auto extend = [&](const Eigen::Vector2d& p) {
    if (!p.allFinite()) return;
    x0 = std::min(x0, p(0));
    y0 = std::min(y0, p(1));
    x1 = std::max(x1, p(0));
    y1 = std::max(y1, p(1));
  };
  for (const auto& p : ref) extend(p.head<2>());
  bool points = true;
  for (const LandmarkVertex& l : trial.graph.landmarks) {
    if (l.kind == LandmarkKind::kLine) points = false;
  }
  if (points) {
    for (const auto& [id, p] : trial.true_landmarks) extend(p);
  }
  for (const WallSegment& w : trial.walls) {
    extend(w.a);
    extend(w.b);
  }
  SvgCanvas canvas(x0, y0, x1, y1, 1000);
  const double ui = canvas.ui_scale();
  std::vector<LegendEntry> legend;
  for (const WallSegment& w : trial.walls) {
    canvas.Segment(w.a, w.b, "#000", 2.0 * ui);
  }
  if (!trial.walls.empty()) legend.push_back({"#000", "walls (line features)"});
  std::vector<Eigen::Vector2d> line;
  for (const auto& p : ref) line.push_back(p.head<2>());
  canvas.Polyline(line, "#555", 2.5 * ui, 0.8);
  legend.push_back(
      {"#555", trial.reference_is_truth ? "ground truth" : "batch optimum"});
  if (points) {
    for (const auto& [id, p] : trial.true_landmarks) {
      canvas.Circle(p, 3.0 * ui, "#555", 0.8);
    }
  }
  for (const Aggregate& a : aggs) {
    if (!a.has_first) continue;
    line.clear();
    for (const auto& p : a.first.pose) line.push_back(p.head<2>());
    canvas.Polyline(line, Colour(a.name), 1.2 * ui, 0.9);
    legend.push_back({Colour(a.name), a.name + " (online)"});
    if (!points) continue;
    for (const auto& [id, p] : a.first.final_estimate.landmarks) {
      canvas.Circle(p, 2.0 * ui, Colour(a.name), 0.9);
      auto c = a.first.landmark_covariances.find(id);
      if (c != a.first.landmark_covariances.end()) {
        canvas.CovarianceEllipse(p, c->second, 3.0, Colour(a.name), 0.8 * ui,
                                 0.7);
      }
    }
  }
  canvas.SetTitle("splam compare: " + trial.name,
                  "online newest-pose estimates after every step; dots: "
                  "final landmarks (EKF with 3-sigma ellipses)");
  canvas.SetLegend(legend);
  canvas.EnableScaleBar();
  return canvas.Write(path);
}

double PeakRssMb() {
  struct rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux: kilobytes
}

}  // namespace

Status ApplySmootherFlags(bool drift_if_default, SmootherOptions* options) {
  Status solver = ParseIncrementalSolver(FLAGS_incremental_solver, options);
  if (!solver.ok())
    return Status::Error("--incremental_solver: " + solver.message());
  options->window_poses = FLAGS_window_poses;
  options->max_window_landmarks = FLAGS_max_window_landmarks;
  options->window_max_iterations = FLAGS_window_iterations;
  if (drift_if_default ||
      !gflags::GetCommandLineFlagInfoOrDie("drift_tolerance").is_default) {
    options->drift_tolerance = FLAGS_drift_tolerance;
  }
  std::string error;
  if (!options->IsValid(&error)) {
    return Status::Error(
        "--window_poses / --window_iterations / "
        "--drift_tolerance: " +
        error);
  }
  return Status::Ok();
}

int CompareCommand(int argc, char** argv) {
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
  if (argc > 1) {
    return Fail(std::string("unexpected argument '") + argv[1] + "'", 2);
  }
  const std::string out_dir = FLAGS_out;
  if (out_dir.empty()) return Fail("--out is required (see --help)", 2);
  if (FLAGS_preset.empty() == FLAGS_input.empty()) {
    return Fail("give exactly one of --preset and --input (see --help)", 2);
  }
  if (FLAGS_runs < 1) return Fail("--runs must be >= 1", 2);
  if (!(FLAGS_odometry_noise_scale > 0 && FLAGS_odometry_noise_scale < 1e3)) {
    return Fail("--odometry_noise_scale must lie in (0, 1000)", 2);
  }
  if (FLAGS_compare_steps < 0) return Fail("--compare_steps must be >= 0", 2);
  if (FLAGS_pose_every < 0) return Fail("--pose_every must be >= 0", 2);
  if (FLAGS_pose_every > 0 && FLAGS_preset != "thesis-lines") {
    return Fail("--pose_every applies to --preset thesis-lines only", 2);
  }
  if (FLAGS_association != "known" && FLAGS_association != "nn") {
    return Fail(
        "--association must be known or nn, got '" + FLAGS_association + "'",
        2);
  }
  ComparisonOptions options;
  {
    const Status w =
        ApplySmootherFlags(/*drift_if_default=*/true, &options.smoother);
    if (!w.ok()) return Fail(w.message(), 2);
  }
  Status s = ParseMarginalizationPolicy(FLAGS_marg, &options.marginalised);
  if (!s.ok()) return Fail("--marg: " + s.message(), 2);

  {
    const std::string e = "," + FLAGS_estimators + ",";
    options.run_ekf = e.find(",ekf,") != std::string::npos;
    options.run_smoother = e.find(",smoother,") != std::string::npos;
    options.run_smoother_marg = e.find(",smoother_marg,") != std::string::npos;
    std::string rest = e;
    for (const char* name : {",ekf,", ",smoother,", ",smoother_marg,"}) {
      size_t at;
      while ((at = rest.find(name)) != std::string::npos)
        rest.erase(at, std::string(name).size() - 1);
    }
    if (rest != "," || !(options.run_ekf || options.run_smoother ||
                         options.run_smoother_marg)) {
      return Fail(
          "--estimators must list ekf, smoother and/or smoother_marg, got '" +
              FLAGS_estimators + "'",
          2);
    }
  }
  JsonObject json;
  std::vector<Trial> trials;
  if (FLAGS_preset == "points") {
    s = MakePointTrials(FLAGS_runs, FLAGS_seed, FLAGS_compare_steps, &trials);
  } else if (FLAGS_preset == "thesis-lines") {
    s = MakeLineTrials(FLAGS_runs, FLAGS_seed, FLAGS_compare_steps, &trials);
  } else if (!FLAGS_preset.empty()) {
    return Fail(
        "unknown --preset '" + FLAGS_preset + "' (points | thesis-lines)", 2);
  } else if (LooksLikeMrclam(FLAGS_input)) {
    s = MakeMrclamTrials(FLAGS_input, FLAGS_max_seconds, &trials, &json);
  } else {
    s = MakeFileTrial(FLAGS_input, &trials);
  }
  if (!s.ok()) return Fail(s.message(), 1);
  // Checked before any estimator runs (a Victoria Park run takes seconds).
  for (const Trial& trial : trials) {
    if (!trial.reference_is_truth && !options.run_smoother) {
      return Fail(trial.name +
                      ": without ground truth the reference is the full "
                      "smoother's optimum; add smoother to --estimators",
                  2);
    }
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Fail("cannot create " + out_dir + ": " + ec.message(), 1);

  std::vector<Aggregate> aggs;
  std::vector<std::string> per_run_rows;
  std::vector<Eigen::Vector3d> ref0;
  bool any_truth = false;
  int max_ekf_dim = 0;
  long input_landmarks = 0;  // distinct landmark ids observed, over runs
  for (size_t i = 0; i < trials.size(); ++i) {
    Trial& trial = trials[i];
    {
      std::set<int64_t> ids;
      for (const Edge& e : trial.graph.edges) {
        if (IsLandmarkEdge(e.kind)) ids.insert(e.other);
      }
      input_landmarks += static_cast<long>(ids.size());
    }
    options.ekf = trial.ekf;
    options.ekf.known_association = FLAGS_association == "known";
    options.smoother_nn_association = FLAGS_association == "nn";
    options.pose_covariances = FLAGS_nees && trial.reference_is_truth;
    options.final_full_solve = !trial.reference_is_truth;
    const int n = static_cast<int>(trial.graph.poses.size());
    options.progress = [&](const std::string& name, int k, int steps) {
      if (k + 1 == steps) {
        std::fprintf(stderr, "\r[%zu/%zu] %s: %-14s step %d/%d   ", i + 1,
                     trials.size(), trial.name.c_str(), name.c_str(), k + 1, n);
      }
    };
    std::vector<EstimatorTrace> traces;
    s = RunComparison(trial.graph,
                      trial.controls.empty() ? nullptr : &trial.controls,
                      options, &traces);
    if (!s.ok()) return Fail(trial.name + ": " + s.message(), 1);
    std::vector<Eigen::Vector3d> ref = trial.reference;
    if (!trial.reference_is_truth) {
      // The full smoother's final solve is the batch optimum.
      for (const EstimatorTrace& t : traces) {
        if (t.name != "smoother") continue;
        for (const PoseVertex& p : trial.graph.poses) {
          ref.push_back(t.final_estimate.poses.at(p.id));
        }
      }
    }
    any_truth = any_truth || trial.reference_is_truth;
    if (aggs.empty()) {
      for (const EstimatorTrace& t : traces) {
        aggs.emplace_back();
        aggs.back().name = t.name;
      }
      ref0 = ref;
    }
    // Per-run metrics (printed as a table for up to 10 runs).
    {
      std::string row = "| " + trial.name + " |";
      for (const EstimatorTrace& t : traces) {
        Aggregate one;
        Accumulate(trial, ref, t, &one);
        char cell[96];
        const double rmse =
            one.samples > 0 ? std::sqrt(one.pos_sq_total / one.samples) : 0.0;
        if (one.nees_samples > 0) {
          std::snprintf(cell, sizeof(cell), " %.3f / %.3f |",
                        one.nees_total / one.nees_samples, rmse);
        } else {
          std::snprintf(cell, sizeof(cell), " - / %.3f |", rmse);
        }
        row += cell;
      }
      per_run_rows.push_back(row);
    }
    for (size_t e = 0; e < traces.size(); ++e) {
      if (traces[e].name == "ekf") {
        max_ekf_dim = std::max(max_ekf_dim, traces[e].state_dim.back());
      }
      Accumulate(trial, ref, traces[e], &aggs[e]);
      if (i == 0) {
        aggs[e].first = std::move(traces[e]);
        aggs[e].has_first = true;
      }
    }
  }
  std::fprintf(stderr, "\n");

  const int runs = static_cast<int>(trials.size());
  double low = 0, high = 0;
  NeesBounds(3, runs, &low, &high);
  json.Set("input", FLAGS_preset.empty() ? FLAGS_input : FLAGS_preset);
  json.Set("runs", runs);
  json.Set("seed", FLAGS_seed);
  json.Set("steps", static_cast<int>(aggs.empty() ? 0 : aggs[0].count.size()));
  json.Set("association", FLAGS_association);
  json.Set("odometry_noise_scale", FLAGS_odometry_noise_scale);
  json.Set("marginalisation", FLAGS_marg);
  json.Set("reference", any_truth ? "ground truth" : "batch optimum");
  json.Set("anees_low", low);
  json.Set("anees_high", high);
  std::printf("%s: %d run(s), reference %s\n",
              FLAGS_preset.empty() ? FLAGS_input.c_str() : FLAGS_preset.c_str(),
              runs, any_truth ? "ground truth" : "batch optimum");
  if (any_truth) {
    std::printf("robot-pose ANEES 95 %% bounds [%.3f, %.3f]\n", low, high);
  }
  std::printf(
      "| estimator | ANEES | inside | position RMSE [m] | heading RMSE [rad] "
      "| ms/step mean | ms/step p99 | total s |\n"
      "|---|---:|---|---:|---:|---:|---:|---:|\n");
  for (const Aggregate& a : aggs) {
    const double anees =
        a.nees_samples > 0 ? a.nees_total / a.nees_samples : NAN;
    const double rmse =
        a.samples > 0 ? std::sqrt(a.pos_sq_total / a.samples) : 0.0;
    const double rmse_h =
        a.samples > 0 ? std::sqrt(a.head_sq_total / a.samples) : 0.0;
    double ms_mean = 0;
    for (double m : a.all_ms) ms_mean += m;
    ms_mean /= std::max<size_t>(1, a.all_ms.size());
    const double p99 = Percentile(a.all_ms, 0.99);
    if (a.nees_samples > 0) {
      json.Set(a.name + "_anees", anees);
      json.Set(a.name + "_inside", anees >= low && anees <= high);
    }
    if (a.update_nees_samples > 0) {
      json.Set(a.name + "_anees_updates",
               a.update_nees_total / a.update_nees_samples);
    }
    json.Set(a.name + "_rmse_m", rmse);
    json.Set(a.name + "_rmse_heading_rad", rmse_h);
    json.Set(a.name + "_ms_per_step", ms_mean);
    json.Set(a.name + "_p99_ms", p99);
    json.Set(a.name + "_seconds", a.seconds);
    json.Set(a.name + "_nees_failures", static_cast<int>(a.nees_failures));
    json.Set(a.name + "_peak_memory_mb", a.peak_memory_mb);
    if (a.name != "ekf") {
      json.Set(a.name + "_marginalised_landmarks",
               static_cast<int>(a.marginalised_landmarks));
      json.Set(a.name + "_restarted_landmarks",
               static_cast<int>(a.restarted_landmarks));
      if (FLAGS_association == "nn") {
        json.Set(a.name + "_associated", a.association.associated);
        json.Set(a.name + "_new_landmarks", a.association.created);
        json.Set(a.name + "_dropped_observations", a.association.dropped);
      }
    }
    char anees_text[32] = "-";
    if (a.nees_samples > 0) std::snprintf(anees_text, 32, "%.3f", anees);
    std::printf("| %s | %s | %s | %.4f | %.5f | %.3f | %.3f | %.2f |\n",
                a.name.c_str(), anees_text,
                a.nees_samples == 0               ? "-"
                : (anees >= low && anees <= high) ? "yes"
                                                  : "no",
                rmse, rmse_h, ms_mean, p99, a.seconds);
    WriteCsv(out_dir + "/" + a.name + ".csv", a, ref0);
  }
  bool any_update = false;
  for (const Aggregate& a : aggs) any_update |= a.update_nees_samples > 0;
  if (any_update) {
    std::printf("ANEES at the update steps only (Fig 5-6):");
    for (const Aggregate& a : aggs) {
      if (a.update_nees_samples == 0) continue;
      const double v = a.update_nees_total / a.update_nees_samples;
      std::printf(" %s %.3f (%s)", a.name.c_str(), v,
                  v < low    ? "below"
                  : v > high ? "above"
                             : "inside");
    }
    std::printf("\n");
  }
  std::printf("peak memory above the process' at each estimator's start [MB]:");
  for (const Aggregate& a : aggs)
    std::printf(" %s %.1f", a.name.c_str(), a.peak_memory_mb);
  std::printf("\n");
  for (const Aggregate& a : aggs) {
    if (a.marginalised_landmarks + a.restarted_landmarks == 0) continue;
    std::printf(
        "%s: a marginalised landmark was seen again and started afresh %ld "
        "times (no loop closure through it); %ld landmarks out of the state at "
        "the end (over all runs)\n",
        a.name.c_str(), a.restarted_landmarks, a.marginalised_landmarks);
  }
  for (const Aggregate& a : aggs) {
    if (a.association.observations == 0) continue;
    std::printf(
        "%s: nearest-neighbour association of %d observations: %d to a "
        "landmark in the map, %d new landmarks (the input's ids name %ld), %d "
        "dropped as ambiguous (over all runs)\n",
        a.name.c_str(), a.association.observations, a.association.associated,
        a.association.created, input_landmarks, a.association.dropped);
  }
  if (per_run_rows.size() > 1 && per_run_rows.size() <= 10) {
    std::printf("\nper run: ANEES / position RMSE [m]\n| run |");
    for (const Aggregate& a : aggs) std::printf(" %s |", a.name.c_str());
    std::printf("\n|---|");
    for (size_t e = 0; e < aggs.size(); ++e) std::printf("---:|");
    std::printf("\n");
    for (const std::string& row : per_run_rows)
      std::printf("%s\n", row.c_str());
  }
  // Per-step cost over the run: tenths of the steps, run-averaged.
  if (!aggs.empty()) {
    const size_t n = aggs[0].count.size();
    std::printf(
        "\nms per step by progress through the run (mean over the "
        "tenth ending there; EKF state size in brackets)\n| steps |");
    for (const Aggregate& a : aggs) std::printf(" %s |", a.name.c_str());
    std::printf("\n|---:|");
    for (size_t e = 0; e < aggs.size(); ++e) std::printf("---:|");
    std::printf("\n");
    for (int d = 1; d <= 10; ++d) {
      const size_t b = n * (d - 1) / 10, end = n * d / 10;
      if (end <= b) continue;
      std::printf("| %zu |", end);
      for (const Aggregate& a : aggs) {
        double ms = 0, dim = 0;
        int c = 0;
        for (size_t k = b; k < end && k < a.count.size(); ++k) {
          ms += a.ms_sum[k];
          dim += a.dim_sum[k];
          c += a.count[k];
        }
        if (a.name == "ekf") {
          std::printf(" %.3f (%.0f) |", ms / std::max(1, c),
                      dim / std::max(1, c));
        } else {
          std::printf(" %.3f |", ms / std::max(1, c));
        }
      }
      std::printf("\n");
    }
  }
  const double rss = PeakRssMb();
  json.Set("peak_rss_mb", rss);
  json.Set("ekf_max_state_dim", max_ekf_dim);
  json.Set("ekf_covariance_mb",
           8.0 * max_ekf_dim * static_cast<double>(max_ekf_dim) / 1e6);
  std::printf(
      "\npeak RSS of the process %.1f MB; EKF covariance at its largest %d x "
      "%d = %.2f MB\n",
      rss, max_ekf_dim, max_ekf_dim, 8.0 * max_ekf_dim * max_ekf_dim / 1e6);

  // Pictures.
  std::vector<PlotSeries> nees_series, time_series;
  for (const Aggregate& a : aggs) {
    PlotSeries nees, time;
    nees.label = time.label = a.name;
    nees.colour = time.colour = Colour(a.name);
    for (size_t k = 0; k < a.count.size(); ++k) {
      if (a.nees_count[k] > 0) {
        nees.x.push_back(static_cast<double>(k));
        nees.y.push_back(a.nees_sum[k] / a.nees_count[k]);
      }
      time.x.push_back(static_cast<double>(k));
      time.y.push_back(a.ms_sum[k] / std::max(1, a.count[k]));
    }
    if (!nees.x.empty()) nees_series.push_back(nees);
    time_series.push_back(time);
  }
  if (!nees_series.empty()) {
    PlotSeries lo, hi;
    lo.label = "95 % bounds";
    lo.colour = hi.colour = "#555";
    lo.dashed = hi.dashed = true;
    lo.x = hi.x = {nees_series[0].x.front(), nees_series[0].x.back()};
    lo.y = {low, low};
    hi.y = {high, high};
    nees_series.push_back(lo);
    nees_series.push_back(hi);
    PlotOptions po;
    po.title = "Robot-pose NEES, " + std::to_string(runs) + " run(s): " +
               (FLAGS_preset.empty() ? FLAGS_input : FLAGS_preset);
    if (!FLAGS_preset.empty() && FLAGS_odometry_noise_scale != 1.0) {
      char scale[64];
      std::snprintf(scale, sizeof(scale), ", odometry noise x%g",
                    FLAGS_odometry_noise_scale);
      po.title += scale;
    }
    po.subtitle =
        "average over runs per step; dashed: two-sided 95 % chi-square bounds";
    po.x_label = "step (graph pose)";
    po.y_label = "NEES";
    po.y_min = 0.0;
    // The scale follows the 99th percentile of the plotted NEES, so that a
    // start-up transient of a few steps (thesis-lines --pose_every: the
    // stationary robot's first prediction steps) does not flatten the rest;
    // values above the top are drawn at the top.
    std::vector<double> plotted;
    for (const PlotSeries& c : nees_series) {
      plotted.insert(plotted.end(), c.y.begin(), c.y.end());
    }
    const double top =
        std::max(2.0 * high, std::min(Percentile(plotted, 0.99), 40.0 * high));
    po.y_max = std::max(8.0, top);
    if (Percentile(plotted, 1.0) > po.y_max) {
      po.subtitle += "; values above the top are drawn at the top";
    }
    s = WriteLinePlotSvg(out_dir + "/nees.svg", nees_series, po);
    if (!s.ok()) return Fail(s.message(), 1);
  }
  PlotOptions to;
  to.title = "Time per step";
  to.subtitle = "wall clock, mean over runs";
  to.x_label = "step (graph pose)";
  to.y_label = "ms";
  s = WriteLinePlotSvg(out_dir + "/time.svg", time_series, to);
  if (s.ok()) s = WriteMap(out_dir + "/map.svg", trials[0], ref0, aggs);
  if (s.ok()) s = json.Write(out_dir + "/summary.json");
  if (!s.ok()) return Fail(s.message(), 1);
  std::printf(
      "wrote %s/{ekf,smoother,smoother_marg}.csv, nees.svg, time.svg, "
      "map.svg, summary.json\n",
      out_dir.c_str());
  return 0;
}

}  // namespace splam
