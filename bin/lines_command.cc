// splam lines: laser line-feature SLAM on a simulated world or a real log.
#include <gflags/gflags.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_set>
#include <vector>

#include "bin/commands.h"
#include "datasets/internal/rng.h"
#include "datasets/laser_log_reader.h"
#include "datasets/laser_simulator.h"
#include "datasets/tum_writer.h"
#include "datasets/world.h"
#include "factors/chi_square.h"
#include "factors/line_factor.h"
#include "factors/motion_model.h"
#include "factors/se2.h"
#include "frontend/loop_closure.h"
#include "frontend/odometry_calibration.h"
#include "frontend/scan_matcher.h"
#include "solvers/ekf.h"
#include "solvers/line_slam.h"
#include "viz/json.h"
#include "viz/line_map_svg.h"

DECLARE_string(out);     // `splam solve`
DECLARE_string(input);   // `splam solve`
DECLARE_string(format);  // `splam solve`
DECLARE_bool(progress);  // `splam solve`
DECLARE_int32(seed);     // `splam consistency`
DECLARE_int32(steps);    // `splam consistency`
DECLARE_int32(runs);     // `splam consistency`
// Shared with `splam active` (--world, default "points") and `splam compare`
// (--association, default "known"); this command's defaults are "" (no
// world: --input) and "nn", applied when the flag is left unset.
DECLARE_string(world);
DECLARE_string(association);
DEFINE_double(odometry_noise_fraction, 0.05,
              "lines, CARMEN logs: odometry noise sigma per metre travelled");
DEFINE_double(
    odometry_noise_deg_per_m, 2.0,
    "lines, CARMEN logs: heading noise sigma [deg] per metre travelled");
DEFINE_double(odometry_noise_turn_fraction, -1,
              "lines, real logs: heading noise sigma per radian turned (-1: 0 "
              "for CARMEN logs, whose noise splam adds itself, 0.1 for the "
              "raw wheel odometry of Duke and Mines)");
DEFINE_double(odometry_noise_turn_m_per_rad, -1,
              "lines, real logs: x and y noise sigma [m] per radian turned, "
              "in quadrature (-1: 0 for CARMEN logs, 0.05 for the raw wheel "
              "odometry of Duke and Mines: wheels scrub in turns)");
DEFINE_string(odometry_turn_gain, "",
              "lines, raw wheel odometry (Duke, Mines): auto|G: multiply the "
              "odometry's turns by G, or by the gain that scan matching "
              "measures over the whole log before the run "
              "(frontend/odometry_calibration.h; default auto; CARMEN logs "
              "take only 1: their odometry is simulated)");
DEFINE_double(
    min_scan_distance, 0.2,
    "lines, real logs: use a scan only after this much travel [m] ...");
DEFINE_double(min_scan_rotation_deg, 10.0,
              "lines, real logs: ... or this much rotation");
DEFINE_int32(max_scans, 0,
             "lines, real logs: stop after this many scans (0: all)");
DEFINE_double(min_line_length, -1,
              "lines: minimum line length [m] (-1: 0.5 sim, 1.0 real)");
DEFINE_double(wall_sigma, -1,
              "lines: a wall's perpendicular deviation from a straight line "
              "at each segment end [m], added to the line covariance "
              "(-1: 0 sim, 0.02 real)");
DEFINE_double(segment_max_offset, 0.15,
              "lines: the final segment map keeps an observed segment only "
              "where both end points lie within this distance [m] of its "
              "feature's final line (inf: keep all)");
DEFINE_double(gate_probability, -1,
              "lines: chi-square gate probability (-1: 0.9999 sim, 0.99 real)");
DEFINE_double(
    line_sigma_alpha_deg, -1,
    "lines: added to every line's alpha sigma [deg] (-1: 0 sim, 1 real)");
DEFINE_double(
    line_sigma_d, -1,
    "lines: added to every line's d sigma [m] (-1: 0 sim, 0.05 real)");
DEFINE_int32(confirm_scans, -1,
             "lines: scans to confirm a new line (-1: 2 sim, 3 real)");
DEFINE_double(
    segment_gate, -1,
    "lines: along-line gap [m] allowed between an observed segment and the "
    "mapped feature (-1: 1.0)");
DEFINE_double(max_range, 15.0,
              "lines, real logs: ignore returns beyond this range [m]");
DEFINE_string(scan_matching, "",
              "lines: on|off: ICP between consecutive scans fused with the "
              "odometry as the odometry factor (default: on for real logs, "
              "off for simulated worlds)");
DEFINE_double(scan_match_extra_sigma, -1,
              "lines: added to the scan match's x and y sigma [m] (-1: 0.005 "
              "real, 0 sim)");
DEFINE_double(scan_match_slide_sigma, -1,
              "lines: a corridor's scan match is kept with this sigma [m] "
              "more along the corridor, where the odometry decides (-1: 1 "
              "real, 0 sim; 0: a corridor is a failed match)");
DEFINE_double(scan_match_extra_sigma_deg, -1,
              "lines: added to the scan match's heading sigma [deg] (-1: 0.1 "
              "real, 0 sim)");
DEFINE_int32(loop_submap_half_window, 5,
             "lines, real logs: match a loop candidate j (ICP stage) against "
             "the returns of scans j - h .. j + h at their estimates (0: scan "
             "j alone)");
DEFINE_int32(scan_match_submap, -1,
             "lines, real logs: match each scan against the returns of the "
             "previous n used scans at their current estimates, not the "
             "previous scan alone (-1: 10; 0 or 1: the previous scan)");
DEFINE_string(loop_closure, "",
              "lines: on|off: match each scan against earlier scans near its "
              "estimate and add accepted matches as loop-closure factors "
              "(default: as --scan_matching)");
DEFINE_double(loop_max_correction, 1.0,
              "lines: drop a loop match that moved more than this from its "
              "guess [m]: it slid along a corridor (inf: no bound)");
DEFINE_double(loop_radius, 3.0,
              "lines: loop-closure search radius around the estimate [m]");
DEFINE_string(wide_loop_search, "on",
              "lines: on|off: when no loop was found for a while, search "
              "revisits beyond ICP's reach by correlative matching within a "
              "radius that grows with the path since the earlier scan");
DEFINE_string(losses, "",
              "lines: robust losses per factor family, e.g. "
              "\"landmark=dcs:4\" (families odom, loop, landmark, prior; "
              "default: landmark=dcs:4 for real logs, none for worlds)");
DEFINE_double(scan_match_gate, 0.999,
              "lines: chi-square probability (3 dof) beyond which a scan match "
              "that disagrees with the odometry is not used");

namespace splam {
namespace {

constexpr char kHelp[] =
    R"(splam lines - laser line-feature SLAM (thesis chapter 5)

usage:
  splam lines --world office|divider|FILE --out DIR [--seed 1] [--steps 3000]
              [--runs 1] [--association nn|known]
  splam lines --input LOG --out DIR [--format auto|carmen|duke|mines]
              [--odometry_noise_fraction 0.05] [--odometry_noise_deg_per_m 2]
              [--scan_matching on|off] [--loop_closure on|off]
              [--loop_radius 3] [--loop_max_correction 1]
              [--loop_submap_half_window 5]
              [--scan_match_slide_sigma -1]
              [--wide_loop_search on|off]
              [--odometry_noise_turn_fraction -1]
              [--odometry_noise_turn_m_per_rad -1] [--losses landmark=dcs:4]
              [--odometry_turn_gain auto|G] [--scan_match_submap -1]
              [--wall_sigma -1] [--segment_max_offset 0.15]

Simulation: the robot drives the world's waypoint route (unicycle, dt 0.055 s,
control noise sigma_v 0.05 m/s, sigma_omega 2 deg/s), scanning every 50 steps
(361 beams over +-90 deg, 8 m, sigma_r 0.02 m). Lines are extracted
(split-and-merge, covariance by eq. 5.12-5.18), associated (nearest neighbour
in a 99.99 % chi-square gate, new lines confirmed after 2 scans) and smoothed
incrementally. With --runs R > 1 the seeds S..S+R-1 are run and the NEES of
the newest pose after each scan is averaged over the runs (95 % band
chi2(0.025, 3R)/R .. chi2(0.975, 3R)/R).

Real logs: CARMEN (.log or .log.gz; the Radish logs hold corrected poses, so
odometry is built from consecutive corrected poses plus seeded Gaussian noise
of --odometry_noise_fraction of the distance on x and y and
--odometry_noise_deg_per_m on the heading, with floors of 1 cm and 0.25 deg;
ATE is against the corrected poses), Duke DP-SLAM loop5.log and Mines
ParisTech exp1/exp2.dat (raw wheel odometry, modelled with the same noise
model plus --odometry_noise_turn_fraction 0.1 of the turn on the heading and
--odometry_noise_turn_m_per_rad 0.05 m per radian of turn on x and y, in
quadrature: wheels slip and scrub in turns; no reference trajectory). Their
turns are multiplied by --odometry_turn_gain: by default the gain scan
matching measures before the run (every pair matched from the raw odometry,
least squares through the origin over the fused turns of 3 deg or more;
Mines' ticks turn about 7 % too little). A real log's line covariance adds
1 deg and 5 cm in quadrature and a wall's deviation from a straight line,
--wall_sigma 0.02 m at each segment end (frontend/line_extraction.h,
WallDeviationCovariance). In simulation the EKF beside the smoother gets the
same line covariances, --line_sigma_* and --wall_sigma included.

Scan matching (--scan_matching, default on for real logs, off for worlds):
consecutive used scans are matched by point-to-line ICP from the odometry
(frontend/scan_matcher.h), on real logs each scan against the returns of the
previous --scan_match_submap scans (default 10) at their estimates; a match is
fused with the odometry (information
weighted) and the result is the odometry factor. In a corridor (one
direction degenerate) the match is kept across the corridor and in heading,
with --scan_match_slide_sigma (default 1 m on real logs) more sigma along it,
where the odometry then decides (scan_match_fused_corridor). A match that
fails (too few points, poor overlap, a degenerate geometry otherwise, no
convergence) or disagrees with the odometry beyond --scan_match_gate leaves
the odometry alone; the counts are in summary.json (scan_match_*).
Loop closures (--loop_closure, default as --scan_matching): each scan is also
matched against up to 6 earlier scans (at least 50 scans back) within
--loop_radius of its estimate and 0.8 rad of its heading, from 5 headings
5 deg apart; the best match is kept if it holds >= 60 % of the points with an
RMS residual <= 2 cm and moved at most --loop_max_correction (1 m) from its
guess (one that moved further slid along a corridor), and becomes a
relative-pose factor (frontend/loop_closure.h; counts in summary.json,
loop_*; a corridor is never a loop match). On real logs the
earlier scan j is matched together with its neighbours j - h .. j + h
(--loop_submap_half_window h, default 5; 0: scan j alone). After 20 m without
a closure, --wide_loop_search (default on) also searches the nearest earlier
places within 3 m + 15 % of the path since them (at most 6 m) by
correlative matching (frontend/correlative_matcher.h), refines by ICP (RMS
<= 3.5 cm) and adds the match once a second scan's match agrees, with 1 m
more sigma along its weakest direction (counts: wide_loop_*).
Robust losses (--losses): on real logs the line observations get DCS with
Phi = 4, so a wrong association that the scan matches contradict loses its
weight instead of bending the map.

writes:
  DIR/map.svg       segment map, trajectory (and reference), the last scan;
                    on real logs every scan's returns at the estimate (grey),
                    those of the first and last 20 scans in colour
  DIR/world.svg     (simulation) the world, its route and the start pose
  DIR/trajectory.tum (real logs) the estimated pose of every used scan at its
                    log time (its record index where the log's times do not
                    increase, e.g. Duke's, which has none; TUM: t x y z qx
                    qy qz qw)
  DIR/summary.json  scans, lines, poses, seconds, final_cost, ate_m (RMS
                    position error after a rigid 2D alignment),
                    segment_crossings (pairs of mapped segments of different
                    features that cross 0.1 m or more inside both: a wall
                    mapped twice at an angle; the final map keeps a
                    segment only within --segment_max_offset of its line,
                    segments_dropped counts the others), line_chi2_median and
                    line_chi2_p90 (the line observations' squared whitened
                    residuals at the estimate; chi2(2): 1.39 and 4.61; absent
                    without observations), on real logs
                    loop_max_correction_m (null: no bound) and the loop_*
                    counts,
                    wall_sigma_m and, in
                    simulation, line_error_alpha_rad, line_error_d_m (RMS over
                    the mapped lines against the true walls), anees
                    (newest-pose NEES averaged over scans and runs), and
                    the EKF's on the same data beside them (ekf_anees,
                    ekf_ate_m, ekf_lines, ekf_nees_inside_fraction),
                    anees_low, anees_high, nees_inside_fraction; on real
                    logs cloud_cells (5 cm cells hit by the returns at the
                    estimate: the fewer, the sharper the map) and
                    cloud_cells_odometry (the same at dead reckoning, with
                    the turn gain on raw odometry), odometry_turn_gain,
                    odometry_turn_gain_mode, odometry_turn_gain_pairs and
                    odometry_turn_gain_seconds (raw odometry)
)";

int Fail(const std::string& message, int code) {
  std::cerr << "splam lines: " << message << "\n";
  return code;
}

// RMS position error after the least-squares rigid alignment (2D Umeyama
// without scale) of `estimate` onto `reference`.
double AlignedAte(const std::vector<Eigen::Vector2d>& estimate,
                  const std::vector<Eigen::Vector2d>& reference) {
  const size_t n = std::min(estimate.size(), reference.size());
  if (n == 0) return 0.0;
  Eigen::Vector2d me = Eigen::Vector2d::Zero(), mr = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) me += estimate[i] / n, mr += reference[i] / n;
  Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < n; ++i)
    c += (reference[i] - mr) * (estimate[i] - me).transpose();
  const double angle = std::atan2(c(1, 0) - c(0, 1), c(0, 0) + c(1, 1));
  const Eigen::Matrix2d R = Rotation2(angle);
  double sum = 0;
  for (size_t i = 0; i < n; ++i) {
    sum += (R * (estimate[i] - me) + mr - reference[i]).squaredNorm();
  }
  return std::sqrt(sum / n);
}

// The features whose observations the robust loss mostly rejects: mean
// weight below 0.5 (DCS on real logs; none under least squares).
std::set<int64_t> RejectedFeatures(const LineSlam& slam) {
  std::map<int64_t, std::pair<double, int>> sum;  // weight sum, count
  for (const FactorWeight& w : slam.smoother().LandmarkWeights()) {
    sum[w.b].first += w.weight;
    ++sum[w.b].second;
  }
  std::set<int64_t> rejected;
  for (const auto& [id, ws] : sum) {
    if (ws.first < 0.5 * ws.second) rejected.insert(id);
  }
  return rejected;
}

// The median and 90th percentile (nearest rank) of the line observations'
// squared whitened residuals at the estimate, before the robust loss: with a
// calibrated line covariance about chi2(2)'s 1.39 and 4.61, a little less
// because the estimate was fitted to them.
void SetLineChi2(const LineSlam& slam, JsonObject* json) {
  std::vector<double> chi2;
  for (const FactorWeight& w : slam.smoother().LandmarkWeights()) {
    chi2.push_back(w.chi2);
  }
  if (chi2.empty()) return;
  std::sort(chi2.begin(), chi2.end());
  const auto rank = [&](double q) {
    const size_t i = static_cast<size_t>(std::ceil(q * chi2.size()));
    return chi2[std::min(chi2.size(), std::max<size_t>(i, 1)) - 1];
  };
  json->Set("line_chi2_median", rank(0.5));
  json->Set("line_chi2_p90", rank(0.9));
}

LineMapPicture MapPicture(const LineSlam& slam, const std::string& title) {
  LineMapPicture p;
  p.title = title;
  const std::set<int64_t> rejected = RejectedFeatures(slam);
  for (const auto& [id, segs] : slam.segments().features()) {
    for (const Segment2& s : segs) {
      (rejected.count(id) ? p.rejected_segments : p.map_segments)
          .push_back({s.a, s.b});
    }
  }
  const int n = slam.smoother().num_poses();
  for (int i = 0; i < n; ++i)
    p.trajectory.push_back(slam.smoother().Pose(i).head<2>());
  return p;
}

void AddLastScan(const LaserScan& scan, const Eigen::Vector3d& T_w_robot,
                 LineMapPicture* p) {
  const Eigen::Vector3d T_w_sensor =
      Compose<double>(T_w_robot, scan.T_robot_sensor);
  for (int i = 0; i < scan.size(); ++i) {
    if (scan.IsReturn(i)) {
      p->scan_points.push_back(
          TransformPoint<double>(T_w_sensor, scan.Point(i)));
    }
  }
}

// The returns of scans [first, last) (all by default) at `poses`, one per
// 5 cm cell (appended to `cloud` when given); returns the number of cells:
// the fewer, the sharper the map.
int64_t CloudCells(const std::vector<LaserScan>& scans,
                   const std::vector<Eigen::Vector3d>& poses,
                   std::vector<Eigen::Vector2d>* cloud, size_t first = 0,
                   size_t last = std::numeric_limits<size_t>::max()) {
  std::unordered_set<uint64_t> cells;
  for (size_t k = first; k < last && k < scans.size() && k < poses.size();
       ++k) {
    const Eigen::Vector3d T_w_sensor =
        Compose<double>(poses[k], scans[k].T_robot_sensor);
    for (int i = 0; i < scans[k].size(); ++i) {
      if (!scans[k].IsReturn(i)) continue;
      const Eigen::Vector2d q =
          TransformPoint<double>(T_w_sensor, scans[k].Point(i));
      if (!q.allFinite() || !(q.cwiseAbs().maxCoeff() < 1e6)) continue;
      // Two 32-bit cell indices in one key (shifting a negative value is
      // undefined before C++20, hence the unsigned casts).
      const uint64_t key =
          (static_cast<uint64_t>(static_cast<uint32_t>(
               static_cast<int32_t>(std::floor(q(0) / 0.05))))
           << 32) |
          static_cast<uint32_t>(static_cast<int32_t>(std::floor(q(1) / 0.05)));
      if (cells.insert(key).second && cloud != nullptr) cloud->push_back(q);
    }
  }
  return static_cast<int64_t>(cells.size());
}

LineSlamOptions BaseOptions(bool real) {
  LineSlamOptions o;
  o.extraction.min_length_m =
      FLAGS_min_line_length >= 0 ? FLAGS_min_line_length : (real ? 1.0 : 0.5);
  if (real) {
    // Real walls are not perfect lines and range errors are not independent:
    // a floor on the line covariance keeps the smoother from trusting one
    // scan's wall more than odometry.
    o.extraction.sigma_range_m = 0.02;
    o.extraction.split_distance_m = 0.1;
    o.extraction.max_rms_sigma = 2.5;
    o.extraction.min_points = 10;
    o.extra_sigma_alpha_rad = 1.0 * kPi / 180;
    o.extra_sigma_d_m = 0.05;
    o.gate_probability = 0.99;
    o.confirm_scans = 3;
    o.tentative_sigma_alpha_rad = 0.05;
    o.tentative_sigma_d_m = 0.15;
  }
  if (FLAGS_gate_probability > 0) o.gate_probability = FLAGS_gate_probability;
  if (FLAGS_line_sigma_alpha_deg >= 0) {
    o.extra_sigma_alpha_rad = FLAGS_line_sigma_alpha_deg * kPi / 180;
  }
  if (FLAGS_line_sigma_d >= 0) o.extra_sigma_d_m = FLAGS_line_sigma_d;
  o.wall_sigma_m = FLAGS_wall_sigma >= 0 ? FLAGS_wall_sigma : (real ? 0.02 : 0);
  o.final_segment_max_offset_m = FLAGS_segment_max_offset;
  if (FLAGS_confirm_scans > 0) o.confirm_scans = FLAGS_confirm_scans;
  if (FLAGS_segment_gate >= 0) o.segment_gate_m = FLAGS_segment_gate;
  const std::string losses =
      FLAGS_losses.empty() ? (real ? "landmark=dcs:4" : "") : FLAGS_losses;
  // Validated in LinesCommand before any run.
  if (!losses.empty()) (void)ParseFamilyLosses(losses, &o.smoother);
  return o;
}

// Scan matching in `splam lines`: the match is FUSED with the odometry, not
// used instead of it. Both are independent measurements of one relative pose
// (the odometry only seeds ICP's basin), so the information-weighted fusion is
// the better estimate of the two; where the scans constrain a direction
// weakly (a corridor that is not quite degenerate) the odometry keeps that
// direction instead of an arbitrary ICP value, and a match that disagrees with
// the odometry beyond the gate (a wrong ICP basin) is not used at all.
// The match is NOT independent of the line factors (both come from the same
// ranges), so the smoother is somewhat overconfident with it: off by default
// in simulation, where the NEES is measured.
struct ScanMatching {
  bool on = false;
  ScanMatcherOptions options;
  int fused = 0, disagrees = 0, slid = 0;
  std::map<std::string, int> failed;  // by outcome
  double seconds = 0;
  std::vector<Eigen::Vector2d> path;  // composed factor poses

  ScanMatching(bool real, const Eigen::Vector3d& T0) : path{T0.head<2>()} {
    on = FLAGS_scan_matching.empty() ? real : FLAGS_scan_matching == "on";
    options.extra_sigma_translation_m = FLAGS_scan_match_extra_sigma >= 0
                                            ? FLAGS_scan_match_extra_sigma
                                            : (real ? 0.005 : 0.0);
    options.extra_sigma_rotation_rad = (FLAGS_scan_match_extra_sigma_deg >= 0
                                            ? FLAGS_scan_match_extra_sigma_deg
                                            : (real ? 0.1 : 0.0)) *
                                       kPi / 180;
    options.degenerate_slide_sigma_m = FLAGS_scan_match_slide_sigma >= 0
                                           ? FLAGS_scan_match_slide_sigma
                                           : (real ? 1.0 : 0.0);
    pose_ = T0;
  }

  // The odometry factor of scan b after scan a (the odometry when off).
  Status Factor(const LaserScan& a, const LaserScan& b,
                const RelativePoseWithCovariance& odometry,
                RelativePoseWithCovariance* out) {
    *out = odometry;
    if (on) {
      const auto start = std::chrono::steady_clock::now();
      ScanMatchResult match;
      Status s = MatchScans(a, b, odometry.T_a_b, options, &match);
      if (!s.ok()) return s;
      OdometrySource source;
      s = ScanMatchedOdometry(odometry, match, FLAGS_scan_match_gate, out,
                              &source);
      if (!s.ok()) return s;
      seconds += std::chrono::duration<double>(
                     std::chrono::steady_clock::now() - start)
                     .count();
      last_fused_turn_ = source == OdometrySource::kFused
                             ? std::optional<double>(match.T_a_b(2))
                             : std::nullopt;
      if (source == OdometrySource::kFused) ++fused;
      if (source == OdometrySource::kFused && match.slid) ++slid;
      if (source == OdometrySource::kMatchDisagrees) ++disagrees;
      if (source == OdometrySource::kMatchFailed)
        ++failed[ToString(match.outcome)];
    }
    pose_ = Compose<double>(pose_, out->T_a_b);
    path.push_back(pose_.head<2>());
    return Status::Ok();
  }

  /// The turn of the last call's match if it was fused with the odometry.
  std::optional<double> last_fused_turn() const { return last_fused_turn_; }

  void Report(JsonObject* json) const {
    json->Set("scan_matching", on ? "on" : "off");
    if (!on) return;
    json->Set("scan_match_fused", fused);
    json->Set("scan_match_fused_corridor", slid);
    json->Set("scan_match_disagrees_with_odometry", disagrees);
    for (const auto& [outcome, count] : failed)
      json->Set("scan_match_failed_" + outcome, count);
    const int total = fused + disagrees + [&] {
      int n = 0;
      for (const auto& [o, c] : failed) n += c;
      return n;
    }();
    json->Set("scan_match_ms_per_pair",
              total > 0 ? 1e3 * seconds / total : 0.0);
  }

 private:
  Eigen::Vector3d pose_;
  std::optional<double> last_fused_turn_;
};

struct SimResult {
  JsonObject json;
  std::vector<double> nees_per_scan;      // newest-pose NEES, per scan
  std::vector<double> ekf_nees_per_scan;  // the EKF's pose NEES, per scan
  int nees_failures = 0;
};

Status RunWorld(const World& world, uint32_t seed, int steps, bool known,
                bool last, const std::string& out_dir, SimResult* result) {
  LaserWorldOptions sim_options;
  sim_options.steps = steps;
  LaserWorldRun sim;
  Status s = SimulateLaserWorld(world, sim_options, seed, &sim);
  if (!s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  const LineSlamOptions slam_options = BaseOptions(false);
  LineSlam slam(slam_options);
  LineSlam::Labeler labels = [&](int k, const LineObservation& l) -> int64_t {
    std::map<int, int> count;
    int total = 0;
    for (int b = l.first_beam; b <= l.last_beam; ++b) {
      const int w = sim.hit_wall[k][b];
      if (w < 0) continue;
      ++count[world.line_of_wall[w]];
      ++total;
    }
    for (const auto& [line, c] : count) {
      if (2 * c > total) return line;
    }
    return -1;
  };
  s = slam.Start(sim.true_poses[0], sim.scans[0], &labels, known);
  if (!s.ok()) return s;
  auto nees_of = [&](int k) {
    Eigen::MatrixXd cov;
    if (!slam.smoother().MarginalCovariance({k}, {}, &cov).ok()) {
      ++result->nees_failures;
      return;
    }
    Eigen::Vector3d e = slam.smoother().Pose(k) - sim.true_poses[k];
    e(2) = WrapAngle(e(2));
    result->nees_per_scan.push_back(e.dot(cov.inverse() * e));
  };
  // The EKF (solvers/ekf.h, eq. 5.22-5.37) for comparison, on the same
  // odometry factors and the same extracted lines: known association uses
  // the same labels (unlabelled lines are left out), nn the EKF's own
  // exclusive nearest neighbour in its 99.99 % gate. It has no tentative
  // features, so every unassociated line becomes a feature at once.
  EkfOptions ekf_options;
  ekf_options.known_association = known;
  Ekf ekf(ekf_options);
  double ekf_seconds = 0;
  int ekf_new_features = 0;
  auto ekf_update = [&](int k) -> Status {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<LineObservation> lines;
    Status es = ExtractLines(sim.scans[k], slam_options.extraction, &lines);
    if (!es.ok()) return es;
    AddWallModelError(slam_options, &lines);  // as LineSlam's
    std::vector<EkfObservation> obs;
    for (const LineObservation& l : lines) {
      const int64_t label = labels(k, l);
      if (known && label < 0) continue;
      EkfObservation o;
      o.kind = EdgeKind::kLine;
      o.z = l.line;
      o.covariance = l.covariance;
      o.landmark = label;
      obs.push_back(o);
    }
    EkfUpdateSummary summary;
    es = ekf.Update(obs, &summary);
    ekf_new_features += summary.new_features;
    ekf_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    return es;
  };
  s = ekf.Initialize(sim.true_poses[0], Eigen::Matrix3d::Zero());
  if (s.ok()) s = ekf_update(0);
  if (!s.ok()) return Status::Error("EKF: " + s.message());
  std::vector<Eigen::Vector2d> ekf_path{ekf.Pose().head<2>()};
  ScanMatching matching(false, sim.true_poses[0]);
  for (size_t k = 1; k < sim.scans.size(); ++k) {
    RelativePoseWithCovariance odometry;
    s = matching.Factor(sim.scans[k - 1], sim.scans[k], sim.odometry[k - 1],
                        &odometry);
    if (!s.ok()) return s;
    const Eigen::Matrix3d info = RelativePoseFactorInformation(odometry);
    s = slam.AddScan(odometry.T_a_b, info, sim.scans[k], &labels, known);
    if (!s.ok()) return s;
    nees_of(static_cast<int>(k));
    const auto t0 = std::chrono::steady_clock::now();
    s = ekf.PredictRelative(odometry.T_a_b, info);
    ekf_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    if (s.ok()) s = ekf_update(static_cast<int>(k));
    if (!s.ok()) return Status::Error("EKF: " + s.message());
    Eigen::Vector3d e = ekf.Pose() - sim.true_poses[k];
    e(2) = WrapAngle(e(2));
    result->ekf_nees_per_scan.push_back(
        e.dot(ekf.PoseCovariance().inverse() * e));
    ekf_path.push_back(ekf.Pose().head<2>());
  }
  const SolveSummary final_solve = slam.Finish();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count() -
      ekf_seconds;
  std::vector<Eigen::Vector2d> est, ref;
  for (size_t k = 0; k < sim.true_poses.size(); ++k) {
    est.push_back(slam.smoother().Pose(static_cast<PoseId>(k)).head<2>());
    ref.push_back(sim.true_poses[k].head<2>());
  }
  // Line errors against the true walls (majority label of each feature).
  double sa = 0, sd = 0;
  int nl = 0, unlabelled = 0;
  for (LandmarkId id : slam.features()) {
    auto v = slam.votes().find(id);
    if (v == slam.votes().end() || v->second.empty()) {
      ++unlabelled;
      continue;
    }
    int64_t best = -1, best_count = 0;
    for (const auto& [label, c] : v->second) {
      if (c > best_count) best = label, best_count = c;
    }
    // (alpha, d) and (alpha + pi, -d) are the same line (the smoother's
    // manifold lets d change sign; a wall through the origin has d = 0):
    // compare with the nearer representation.
    const Eigen::Vector2d l = slam.smoother().Landmark(id);
    const Eigen::Vector2d t = world.lines[best];
    const double ea1 = WrapAngle(l(0) - t(0)), ed1 = l(1) - t(1);
    const double ea2 = WrapAngle(l(0) + kPi - t(0)), ed2 = -l(1) - t(1);
    const bool first = ea1 * ea1 + ed1 * ed1 <= ea2 * ea2 + ed2 * ed2;
    sa += first ? ea1 * ea1 : ea2 * ea2;
    sd += first ? ed1 * ed1 : ed2 * ed2;
    ++nl;
  }
  double nees_mean = 0;
  for (double v : result->nees_per_scan) nees_mean += v;
  if (!result->nees_per_scan.empty()) nees_mean /= result->nees_per_scan.size();
  JsonObject& j = result->json;
  j.Set("world", world.name);
  j.Set("seed", static_cast<int64_t>(seed));
  j.Set("association", known ? "known" : "nn");
  j.Set("scans", slam.num_scans());
  j.Set("lines", static_cast<int64_t>(slam.features().size()));
  j.Set("wall_sigma_m", slam_options.wall_sigma_m);
  j.Set("segment_crossings", CountCrossings(slam.segments()));
  j.Set("segments_dropped", slam.segments_dropped());
  SetLineChi2(slam, &j);
  j.Set("poses", slam.smoother().num_poses());
  j.Set("seconds", seconds);
  j.Set("final_cost", final_solve.final_cost);
  j.Set("ate_m", AlignedAte(est, ref));
  j.Set("line_error_alpha_rad", nl > 0 ? std::sqrt(sa / nl) : 0.0);
  j.Set("line_error_d_m", nl > 0 ? std::sqrt(sd / nl) : 0.0);
  j.Set("lines_without_truth", unlabelled);
  j.Set("anees", nees_mean);
  double ekf_nees_mean = 0;
  for (double v : result->ekf_nees_per_scan) ekf_nees_mean += v;
  if (!result->ekf_nees_per_scan.empty()) {
    ekf_nees_mean /= result->ekf_nees_per_scan.size();
  }
  j.Set("ekf_anees", ekf_nees_mean);
  j.Set("ekf_ate_m", AlignedAte(ekf_path, ref));
  j.Set("ekf_lines", static_cast<int64_t>(ekf.NumFeatures()));
  j.Set("ekf_new_features", ekf_new_features);
  j.Set("ekf_seconds", ekf_seconds);
  j.Set("lines_extracted", slam.stats().lines_extracted);
  j.Set("tentative_created", slam.stats().tentative_created);
  j.Set("tentative_deleted", slam.stats().tentative_deleted);
  j.Set("same_feature_twice_in_scan", slam.stats().duplicates_in_scan);
  j.Set("ambiguous_lines", slam.stats().ambiguous);
  matching.Report(&j);
  if (matching.on)
    j.Set("ate_scan_matched_odometry_m", AlignedAte(matching.path, ref));
  if (last) {
    LineMapPicture p =
        MapPicture(slam, "splam lines: " + world.name + " (seed " +
                             std::to_string(seed) + ")");
    for (const WorldWall& w : world.walls) p.true_walls.push_back({w.a, w.b});
    p.reference_trajectory = ref;
    AddLastScan(sim.scans.back(), slam.smoother().Pose(slam.num_scans() - 1),
                &p);
    char sub[200];
    std::snprintf(sub, sizeof(sub), "%d scans, %zu lines, ATE %.3f m",
                  slam.num_scans(), slam.features().size(),
                  AlignedAte(est, ref));
    p.subtitle = sub;
    s = WriteLineMapSvg(out_dir + "/map.svg", p);
    if (!s.ok()) return s;
    LineMapPicture wp;
    wp.title = "world: " + world.name;
    for (const WorldWall& w : world.walls) wp.true_walls.push_back({w.a, w.b});
    wp.waypoints = world.waypoints;
    wp.has_start = true;
    wp.start = world.start;
    s = WriteLineMapSvg(out_dir + "/world.svg", wp);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

int RunSimulation(const std::string& out_dir) {
  World world;
  Status s = BuiltinWorldText(FLAGS_world).empty()
                 ? ReadWorld(FLAGS_world, &world)
                 : BuiltinWorld(FLAGS_world, &world);
  if (!s.ok()) return Fail(s.message(), 1);
  const bool known = FLAGS_association == "known";
  const int steps = gflags::GetCommandLineFlagInfoOrDie("steps").is_default
                        ? 3000
                        : FLAGS_steps;
  const int runs =
      gflags::GetCommandLineFlagInfoOrDie("runs").is_default ? 1 : FLAGS_runs;
  std::vector<double> nees_sum;
  std::vector<int> nees_count;
  std::vector<double> ekf_nees_sum;
  SimResult last;
  double ate_sum = 0, ea_sum = 0, ed_sum = 0, sec_sum = 0, ekf_ate_sum = 0;
  for (int r = 0; r < runs; ++r) {
    SimResult result;
    s = RunWorld(world, static_cast<uint32_t>(FLAGS_seed + r), steps, known,
                 r == runs - 1, out_dir, &result);
    if (!s.ok())
      return Fail("seed " + std::to_string(FLAGS_seed + r) + ": " + s.message(),
                  1);
    if (result.nees_per_scan.size() > nees_sum.size()) {
      nees_sum.resize(result.nees_per_scan.size(), 0.0);
      nees_count.resize(result.nees_per_scan.size(), 0);
    }
    for (size_t k = 0; k < result.nees_per_scan.size(); ++k) {
      nees_sum[k] += result.nees_per_scan[k];
      ++nees_count[k];
    }
    if (result.ekf_nees_per_scan.size() > ekf_nees_sum.size()) {
      ekf_nees_sum.resize(result.ekf_nees_per_scan.size(), 0.0);
    }
    for (size_t k = 0; k < result.ekf_nees_per_scan.size(); ++k) {
      ekf_nees_sum[k] += result.ekf_nees_per_scan[k];
    }
    const std::string js = result.json.ToString();
    auto value = [&](const std::string& key) {
      const size_t p = js.find("\"" + key + "\": ");
      return p == std::string::npos
                 ? 0.0
                 : std::atof(js.c_str() + p + key.size() + 4);
    };
    ate_sum += value("ate_m");
    ekf_ate_sum += value("ekf_ate_m");
    ea_sum += value("line_error_alpha_rad");
    ed_sum += value("line_error_d_m");
    sec_sum += value("seconds");
    if (FLAGS_progress) {
      std::fprintf(stderr, "\rrun %d/%d: ATE %.3f m, ANEES %.2f", r + 1, runs,
                   value("ate_m"), value("anees"));
    }
    last = std::move(result);
  }
  if (FLAGS_progress) std::fprintf(stderr, "\n");
  JsonObject json = last.json;
  if (runs > 1) {
    const double low = ChiSquareQuantile(0.025, 3.0 * runs) / runs;
    const double high = ChiSquareQuantile(0.975, 3.0 * runs) / runs;
    double anees = 0;
    int inside = 0, n = 0;
    for (size_t k = 0; k < nees_sum.size(); ++k) {
      if (nees_count[k] != runs) continue;
      const double v = nees_sum[k] / runs;
      anees += v;
      inside += (v >= low && v <= high);
      ++n;
    }
    json.Set("runs", runs);
    json.Set("anees", n > 0 ? anees / n : 0.0);
    json.Set("anees_low", low);
    json.Set("anees_high", high);
    json.Set("nees_inside_fraction",
             n > 0 ? static_cast<double>(inside) / n : 0.0);
    json.Set("ate_m", ate_sum / runs);
    // The EKF's pose NEES, averaged over the runs per scan like the
    // smoother's (every run has the same number of scans).
    double ekf_anees = 0;
    int ekf_inside = 0;
    for (double v : ekf_nees_sum) {
      ekf_anees += v / runs;
      ekf_inside += (v / runs >= low && v / runs <= high);
    }
    const double ekf_n = static_cast<double>(ekf_nees_sum.size());
    json.Set("ekf_anees", ekf_n > 0 ? ekf_anees / ekf_n : 0.0);
    json.Set("ekf_nees_inside_fraction", ekf_n > 0 ? ekf_inside / ekf_n : 0.0);
    json.Set("ekf_ate_m", ekf_ate_sum / runs);
    json.Set("line_error_alpha_rad", ea_sum / runs);
    json.Set("line_error_d_m", ed_sum / runs);
    json.Set("seconds", sec_sum / runs);
    json.Set("note",
             "ate_m, line errors and seconds are means over the runs; scans, "
             "lines, poses and final_cost are the last run's");
  } else {
    const double low = ChiSquareQuantile(0.025, 3.0),
                 high = ChiSquareQuantile(0.975, 3.0);
    json.Set("anees_low", low);
    json.Set("anees_high", high);
  }
  s = json.Write(out_dir + "/summary.json");
  if (!s.ok()) return Fail(s.message(), 1);
  std::cout << json.ToString();
  return 0;
}

int RunLog(const std::string& out_dir) {
  LaserLog log;
  Status s = ReadLaserLog(FLAGS_input, FLAGS_format, &log);
  if (!s.ok()) return Fail(s.message(), 1);
  const bool has_reference = log.records.front().has_reference;
  // Select scans by travel (odometry or reference).
  std::vector<const LaserLogRecord*> used;
  for (const LaserLogRecord& r : log.records) {
    if (FLAGS_max_scans > 0 && static_cast<int>(used.size()) >= FLAGS_max_scans)
      break;
    const Eigen::Vector3d& p = has_reference ? r.reference : r.odometry;
    if (!used.empty()) {
      const Eigen::Vector3d& q =
          has_reference ? used.back()->reference : used.back()->odometry;
      const Eigen::Vector3d d = Between<double>(q, p);
      if (d.head<2>().norm() < FLAGS_min_scan_distance &&
          std::abs(d(2)) < FLAGS_min_scan_rotation_deg * kPi / 180) {
        continue;
      }
    }
    used.push_back(&r);
  }
  internal::Rng rng(static_cast<uint32_t>(FLAGS_seed), 21);
  const double frac = FLAGS_odometry_noise_fraction;
  const double deg_per_m = FLAGS_odometry_noise_deg_per_m * kPi / 180;
  const double turn_frac = FLAGS_odometry_noise_turn_fraction >= 0
                               ? FLAGS_odometry_noise_turn_fraction
                               : (has_reference ? 0.0 : 0.1);
  const double turn_m_per_rad = FLAGS_odometry_noise_turn_m_per_rad >= 0
                                    ? FLAGS_odometry_noise_turn_m_per_rad
                                    : (has_reference ? 0.0 : 0.05);
  auto covariance_of = [&](const Eigen::Vector3d& delta) {
    const double dist = delta.head<2>().norm();
    const double sxy =
        std::hypot(std::max(0.01, frac * dist), turn_m_per_rad * delta(2));
    const double sth = std::max(
        0.25 * kPi / 180, std::hypot(deg_per_m * dist, turn_frac * delta(2)));
    return Eigen::Vector3d(sxy * sxy, sxy * sxy, sth * sth)
        .asDiagonal()
        .toDenseMatrix();
  };
  const auto start = std::chrono::steady_clock::now();
  const LineSlamOptions slam_options = BaseOptions(true);
  LineSlam slam(slam_options);
  auto clamp_scan = [](LaserScan scan) {
    scan.max_range_m = std::min(scan.max_range_m, FLAGS_max_range);
    return scan;
  };
  const Eigen::Vector3d T0 =
      has_reference ? used[0]->reference : used[0]->odometry;
  s = slam.Start(T0, clamp_scan(used[0]->scan));
  if (!s.ok()) return Fail(s.message(), 1);
  std::vector<Eigen::Vector2d> odometry_path{T0.head<2>()};
  std::vector<Eigen::Vector3d> odometry_poses{T0};
  Eigen::Vector3d dead_reckoning = T0;
  ScanMatching matching(true, T0);
  // The odometry's turn gain (frontend/odometry_calibration.h): fixed, or
  // measured first over the whole log, by matching every scan pair from the
  // raw odometry; the matches the fusion gate keeps are the ones that count.
  // It is measured on consecutive scan pairs whatever --scan_match_submap
  // says: a property of the odometry, and there are no estimates yet to make
  // local maps from. The gate is centred on the raw odometry, and the reader's
  // de-skew (datasets/laser_log_reader.h) used the raw turns too: both are off
  // by the gain's few percent of a turn, which is small next to what they
  // tolerate. (The flag is validated in LinesCommand; auto without scan
  // matching is 1.)
  const bool turn_gain_requested_auto =
      FLAGS_odometry_turn_gain.empty() || FLAGS_odometry_turn_gain == "auto";
  if (has_reference && !turn_gain_requested_auto &&
      std::strtod(FLAGS_odometry_turn_gain.c_str(), nullptr) != 1.0) {
    return Fail(log.source +
                    ": --odometry_turn_gain applies to raw wheel odometry "
                    "(Duke, Mines); this log's odometry is simulated from "
                    "its corrected poses",
                2);
  }
  const bool turn_gain_auto =
      !has_reference && matching.on && turn_gain_requested_auto;
  double turn_gain =
      turn_gain_requested_auto
          ? 1.0
          : std::strtod(FLAGS_odometry_turn_gain.c_str(), nullptr);
  TurnGainEstimator turn_gain_estimator;
  double turn_gain_seconds = 0;
  if (turn_gain_auto) {
    const auto probe_start = std::chrono::steady_clock::now();
    ScanMatching probe(true, T0);
    for (size_t k = 1; k < used.size(); ++k) {
      RelativePoseWithCovariance odo, unused;
      odo.T_a_b = Between<double>(used[k - 1]->odometry, used[k]->odometry);
      odo.covariance = covariance_of(odo.T_a_b);
      s = probe.Factor(clamp_scan(used[k - 1]->scan), clamp_scan(used[k]->scan),
                       odo, &unused);
      if (s.ok() && probe.last_fused_turn()) {
        s = turn_gain_estimator.Add(odo.T_a_b(2), *probe.last_fused_turn());
      }
      if (!s.ok()) {
        return Fail(log.source + ":" + std::to_string(used[k]->source_line) +
                        ": odometry turn gain: " + s.message(),
                    1);
      }
    }
    turn_gain = turn_gain_estimator.gain();
    turn_gain_seconds = std::chrono::duration<double>(
                            std::chrono::steady_clock::now() - probe_start)
                            .count();
  }
  LaserScan previous_scan = clamp_scan(used[0]->scan);
  // Loop closures (frontend/loop_closure.h) need every scan and the current
  // estimate of every pose.
  const bool loops_on =
      FLAGS_loop_closure.empty() ? matching.on : FLAGS_loop_closure == "on";
  LoopClosureOptions loop_options;
  loop_options.search_radius_m = FLAGS_loop_radius;
  loop_options.max_correction_m = FLAGS_loop_max_correction;
  loop_options.wide_search = FLAGS_wide_loop_search == "on";
  loop_options.submap_half_window = FLAGS_loop_submap_half_window;
  LoopClosureStats loop_stats;
  const int submap =
      FLAGS_scan_match_submap >= 0 ? FLAGS_scan_match_submap : 10;
  std::vector<LaserScan> kept_scans{previous_scan};
  std::vector<Eigen::Vector3d> estimates{T0};
  for (size_t k = 1; k < used.size(); ++k) {
    const Eigen::Vector3d& a =
        has_reference ? used[k - 1]->reference : used[k - 1]->odometry;
    const Eigen::Vector3d& b =
        has_reference ? used[k]->reference : used[k]->odometry;
    Eigen::Vector3d delta = Between<double>(a, b);
    if (!has_reference) delta(2) = WrapAngle(turn_gain * delta(2));
    const Eigen::Matrix3d cov = covariance_of(delta);
    if (has_reference) {
      // Seeded noise, exactly the covariance the smoother is told.
      for (int i = 0; i < 3; ++i)
        delta(i) += std::sqrt(cov(i, i)) * rng.Gaussian();
      delta(2) = WrapAngle(delta(2));
    }
    RelativePoseWithCovariance odo;
    odo.T_a_b = delta;
    odo.covariance = cov;
    dead_reckoning = Compose<double>(dead_reckoning, delta);
    odometry_path.push_back(dead_reckoning.head<2>());
    odometry_poses.push_back(dead_reckoning);
    LaserScan scan = clamp_scan(used[k]->scan);
    RelativePoseWithCovariance factor;
    // The reference of the match: the previous scan, or a local map of the
    // previous `submap` scans at their current estimates (MakeSubmapScan, in
    // the previous scan's frame). A cluttered room leaves one scan few
    // usable points (Mines: 52-55 % of the beams without a return); several
    // views of it give ICP more structure to hold on to.
    LaserScan local_map;
    const LaserScan* reference = &previous_scan;
    if (matching.on && submap > 1 && k >= 2) {
      const int last = static_cast<int>(k) - 1;
      const int first = std::max(0, last - submap + 1);
      for (int i = first; i <= last; ++i) {
        estimates[i] = slam.smoother().Pose(static_cast<PoseId>(i));
      }
      s = MakeSubmapScan(kept_scans, estimates, last, first, last, &local_map);
      reference = &local_map;
    }
    if (s.ok()) s = matching.Factor(*reference, scan, odo, &factor);
    if (s.ok()) {
      s = slam.AddScan(factor.T_a_b, RelativePoseFactorInformation(factor),
                       scan);
    }
    kept_scans.push_back(scan);
    estimates.push_back(Eigen::Vector3d::Zero());
    if (s.ok() && loops_on) {
      for (size_t i = 0; i < estimates.size(); ++i) {
        estimates[i] = slam.smoother().Pose(static_cast<PoseId>(i));
      }
      std::vector<LoopClosure> closures;
      s = FindLoopClosures(kept_scans, estimates, static_cast<int>(k),
                           matching.options, loop_options, &closures,
                           &loop_stats);
      for (size_t c = 0; s.ok() && c < closures.size(); ++c) {
        s = slam.smoother().AddRelativePose(
            closures[c].from, closures[c].to, closures[c].T_from_to.T_a_b,
            RelativePoseFactorInformation(closures[c].T_from_to));
      }
    }
    previous_scan = std::move(scan);
    if (!s.ok()) {
      return Fail(log.source + ":" + std::to_string(used[k]->source_line) +
                      ": " + s.message(),
                  1);
    }
    if (FLAGS_progress && (k % 20 == 0 || k + 1 == used.size())) {
      std::fprintf(stderr, "\rscan %zu/%zu, %zu lines", k + 1, used.size(),
                   slam.features().size());
    }
  }
  if (FLAGS_progress) std::fprintf(stderr, "\n");
  const SolveSummary final_solve = slam.Finish();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  JsonObject json;
  json.Set("input", log.source);
  json.Set("format", log.format);
  json.Set("scans", slam.num_scans());
  json.Set("scans_in_log", static_cast<int64_t>(log.records.size()));
  json.Set("lines", static_cast<int64_t>(slam.features().size()));
  json.Set("wall_sigma_m", slam_options.wall_sigma_m);
  json.Set("segment_crossings", CountCrossings(slam.segments()));
  json.Set("segments_dropped", slam.segments_dropped());
  SetLineChi2(slam, &json);
  json.Set("lines_rejected",
           static_cast<int64_t>(RejectedFeatures(slam).size()));
  json.Set("poses", slam.smoother().num_poses());
  json.Set("seconds", seconds);
  json.Set("final_cost", final_solve.final_cost);
  std::vector<Eigen::Vector2d> est, ref;
  for (size_t k = 0; k < used.size(); ++k) {
    est.push_back(slam.smoother().Pose(static_cast<PoseId>(k)).head<2>());
    if (has_reference) ref.push_back(used[k]->reference.head<2>());
  }
  if (has_reference) {
    json.Set("ate_m", AlignedAte(est, ref));
    json.Set("ate_odometry_m", AlignedAte(odometry_path, ref));
    json.Set("odometry_noise_fraction", frac);
    json.Set("odometry_noise_deg_per_m", FLAGS_odometry_noise_deg_per_m);
    json.Set("seed", FLAGS_seed);
  }
  json.Set("lines_extracted", slam.stats().lines_extracted);
  json.Set("tentative_created", slam.stats().tentative_created);
  json.Set("tentative_deleted", slam.stats().tentative_deleted);
  json.Set("ambiguous_lines", slam.stats().ambiguous);
  matching.Report(&json);
  if (matching.on) json.Set("scan_match_submap", submap);
  if (!has_reference) {
    json.Set("odometry_turn_gain", turn_gain);
    json.Set("odometry_turn_gain_mode", turn_gain_auto ? "auto"
                                        : turn_gain_requested_auto
                                            ? "auto (scan matching off: 1)"
                                            : "fixed");
    if (turn_gain_auto) {
      json.Set("odometry_turn_gain_pairs", turn_gain_estimator.pairs_used());
      json.Set("odometry_turn_gain_seconds", turn_gain_seconds);
    }
  }
  json.Set("loop_closure", loops_on ? "on" : "off");
  if (loops_on) {
    json.Set("loop_closures", loop_stats.accepted);
    json.Set("loop_candidates_matched", loop_stats.candidates);
    json.Set("loop_matches_failed", loop_stats.match_failed);
    json.Set("loop_matches_too_far", loop_stats.too_far);
    json.Set("loop_max_correction_m",
             loop_options.max_correction_m);  // inf: null
    json.Set("loop_matches_rejected", loop_stats.rejected);
    json.Set("loop_submap_half_window", loop_options.submap_half_window);
    json.Set("wide_loop_search", loop_options.wide_search ? "on" : "off");
    json.Set("wide_loop_searches", loop_stats.wide_candidates);
    json.Set("wide_loop_ambiguous", loop_stats.wide_ambiguous);
    json.Set("wide_loop_closures", loop_stats.wide_accepted);
    json.Set("wide_loop_unconfirmed", loop_stats.wide_unconfirmed);
  }
  if (matching.on && has_reference) {
    json.Set("ate_scan_matched_odometry_m", AlignedAte(matching.path, ref));
  }
  LineMapPicture p = MapPicture(
      slam,
      "splam lines: " + std::filesystem::path(log.source).filename().string());
  p.reference_trajectory = ref;
  p.odometry_trajectory = odometry_path;
  std::vector<Eigen::Vector3d> final_poses;
  for (size_t k = 0; k < kept_scans.size(); ++k) {
    final_poses.push_back(slam.smoother().Pose(static_cast<PoseId>(k)));
  }
  json.Set("cloud_cells", CloudCells(kept_scans, final_poses, &p.cloud_points));
  json.Set("cloud_cells_odometry",
           CloudCells(kept_scans, odometry_poses, nullptr));
  // Where a loop's end meets its start: the first and last scans' returns in
  // their own colours.
  const size_t ends = std::min<size_t>(20, kept_scans.size() / 4);
  if (ends > 0) {
    CloudCells(kept_scans, final_poses, &p.first_scan_points, 0, ends);
    CloudCells(kept_scans, final_poses, &p.last_scan_points,
               kept_scans.size() - ends);
    p.end_scans = static_cast<int>(ends);
  }
  AddLastScan(used.back()->scan, slam.smoother().Pose(slam.num_scans() - 1),
              &p);
  char sub[200];
  std::snprintf(sub, sizeof(sub), "%d scans, %zu lines%s", slam.num_scans(),
                slam.features().size(),
                has_reference
                    ? (", ATE vs corrected poses " +
                       std::to_string(AlignedAte(est, ref)).substr(0, 5) + " m")
                          .c_str()
                    : "");
  p.subtitle = sub;
  s = WriteLineMapSvg(out_dir + "/map.svg", p);
  if (!s.ok()) return Fail(s.message(), 1);
  // The estimate: the pose of every used scan at its log time, or, where the
  // log has no times that increase (Duke's has none), its record's index.
  Estimate trajectory;
  std::map<PoseId, double> times;
  bool timed = log.format != "duke";
  for (size_t k = 1; timed && k < used.size(); ++k) {
    timed = used[k]->time_s > used[k - 1]->time_s;
  }
  for (size_t k = 0; k < final_poses.size(); ++k) {
    trajectory.poses[static_cast<PoseId>(k)] = final_poses[k];
    times[static_cast<PoseId>(k)] =
        timed ? used[k]->time_s
              : static_cast<double>(used[k] - log.records.data());
  }
  s = WriteTum(out_dir + "/trajectory.tum", trajectory, &times);
  if (!s.ok()) return Fail(s.message(), 1);
  s = json.Write(out_dir + "/summary.json");
  if (!s.ok()) return Fail(s.message(), 1);
  std::cout << json.ToString();
  return 0;
}

}  // namespace

int LinesCommand(int argc, char** argv) {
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
  if (gflags::GetCommandLineFlagInfoOrDie("world").is_default) FLAGS_world = "";
  if (gflags::GetCommandLineFlagInfoOrDie("association").is_default) {
    FLAGS_association = "nn";
  }
  if (argc > 1)
    return Fail(std::string("unexpected argument '") + argv[1] + "'", 2);
  if (FLAGS_out.empty()) return Fail("--out is required (see --help)", 2);
  if (FLAGS_world.empty() == FLAGS_input.empty()) {
    return Fail("give exactly one of --world and --input (see --help)", 2);
  }
  if (FLAGS_association != "nn" && FLAGS_association != "known") {
    return Fail("--association must be nn or known", 2);
  }
  if (!FLAGS_input.empty() && FLAGS_association == "known") {
    return Fail("--association known needs a simulated --world", 2);
  }
  if (!FLAGS_scan_matching.empty() && FLAGS_scan_matching != "on" &&
      FLAGS_scan_matching != "off") {
    return Fail("--scan_matching must be on or off", 2);
  }
  if (FLAGS_loop_submap_half_window < 0 ||
      FLAGS_loop_submap_half_window > 100) {
    return Fail("--loop_submap_half_window must be in [0, 100], not " +
                    std::to_string(FLAGS_loop_submap_half_window),
                2);
  }
  if (!(FLAGS_scan_match_gate > 0 && FLAGS_scan_match_gate < 1)) {
    return Fail("--scan_match_gate must be in (0, 1)", 2);
  }
  if (!std::isfinite(FLAGS_scan_match_slide_sigma) ||
      !(FLAGS_scan_match_slide_sigma >= 0 ||
        FLAGS_scan_match_slide_sigma == -1)) {
    return Fail(
        "--scan_match_slide_sigma must be -1 (default) or a finite "
        "sigma >= 0 [m]",
        2);
  }
  if (!FLAGS_odometry_turn_gain.empty() && FLAGS_odometry_turn_gain != "auto") {
    char* end = nullptr;
    const double g = std::strtod(FLAGS_odometry_turn_gain.c_str(), &end);
    if (end == FLAGS_odometry_turn_gain.c_str() || *end != '\0' ||
        !(g >= 0.5 && g <= 2.0)) {
      return Fail(
          "--odometry_turn_gain must be auto or a number in [0.5, 2], "
          "got \"" +
              FLAGS_odometry_turn_gain + "\"",
          2);
    }
  }
  if (FLAGS_scan_match_submap < -1 || FLAGS_scan_match_submap > 100) {
    return Fail(
        "--scan_match_submap must be -1 (default) or in [0, 100], got " +
            std::to_string(FLAGS_scan_match_submap),
        2);
  }
  if (!FLAGS_loop_closure.empty() && FLAGS_loop_closure != "on" &&
      FLAGS_loop_closure != "off") {
    return Fail("--loop_closure must be on or off", 2);
  }
  if (FLAGS_wide_loop_search != "on" && FLAGS_wide_loop_search != "off") {
    return Fail("--wide_loop_search must be on or off", 2);
  }
  {
    LoopClosureOptions lc;
    std::string error;
    lc.search_radius_m = FLAGS_loop_radius;
    if (!lc.IsValid(&error)) return Fail("--loop_radius: " + error, 2);
    lc.max_correction_m = FLAGS_loop_max_correction;
    if (!lc.IsValid(&error)) {
      return Fail("--loop_max_correction (inf: no bound): " + error, 2);
    }
    SmootherOptions probe;
    if (!FLAGS_losses.empty()) {
      Status ls = ParseFamilyLosses(FLAGS_losses, &probe);
      if (!ls.ok()) return Fail("--losses: " + ls.message(), 2);
    }
  }
  if (!(FLAGS_segment_max_offset > 0)) {
    return Fail("--segment_max_offset must be > 0 [m] (inf: keep all), got " +
                    std::to_string(FLAGS_segment_max_offset),
                2);
  }
  if (!(FLAGS_wall_sigma == -1 ||
        (std::isfinite(FLAGS_wall_sigma) && FLAGS_wall_sigma >= 0))) {
    return Fail(
        "--wall_sigma must be -1 (the default) or a finite value >= 0 "
        "[m], got " +
            std::to_string(FLAGS_wall_sigma),
        2);
  }
  if (FLAGS_runs < 1 || FLAGS_steps < 50)
    return Fail("--runs >= 1 and --steps >= 50", 2);
  if (!(FLAGS_odometry_noise_turn_fraction >= 0 ||
        FLAGS_odometry_noise_turn_fraction == -1) ||
      !std::isfinite(FLAGS_odometry_noise_turn_fraction)) {
    return Fail("--odometry_noise_turn_fraction must be >= 0 (or -1)", 2);
  }
  if (!(FLAGS_odometry_noise_turn_m_per_rad >= 0 ||
        FLAGS_odometry_noise_turn_m_per_rad == -1) ||
      !std::isfinite(FLAGS_odometry_noise_turn_m_per_rad)) {
    return Fail("--odometry_noise_turn_m_per_rad must be >= 0 (or -1)", 2);
  }
  if (!(FLAGS_odometry_noise_fraction > 0) ||
      !(FLAGS_odometry_noise_deg_per_m > 0) || !(FLAGS_max_range > 0)) {
    return Fail(
        "--odometry_noise_fraction, --odometry_noise_deg_per_m and --max_range "
        "must "
        "be positive",
        2);
  }
  std::error_code ec;
  std::filesystem::create_directories(FLAGS_out, ec);
  if (ec) return Fail("cannot create " + FLAGS_out + ": " + ec.message(), 1);
  return FLAGS_world.empty() ? RunLog(FLAGS_out) : RunSimulation(FLAGS_out);
}

}  // namespace splam
