#include "datasets/mrclam_reader.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "datasets/internal/text_parser.h"
#include "factors/angle.h"
#include "factors/noise.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

using internal::LineReader;
using internal::Quote;
using internal::Where;

constexpr int kNumRobots = 5;

// Parses every token of a record as a finite number.
Status ParseRecord(const std::string& where,
                   const std::vector<std::string_view>& tokens,
                   const std::vector<const char*>& names, double* values) {
  if (tokens.size() < names.size()) {
    return Status::Error(where + ": truncated line: expected " +
                         std::to_string(names.size()) + " fields (" +
                         names[tokens.size()] + " missing)");
  }
  if (tokens.size() > names.size()) {
    return Status::Error(where + ": trailing garbage " +
                         Quote(tokens[names.size()]));
  }
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string_view t = tokens[i];
    double v = 0;
    const char* begin = t.data();
    if (!t.empty() && t[0] == '+') ++begin;
    auto [ptr, ec] = std::from_chars(begin, t.data() + t.size(), v);
    if (ec != std::errc() || ptr != t.data() + t.size()) {
      return Status::Error(where + ": " + names[i] +
                           " is not a number: " + Quote(t));
    }
    if (!std::isfinite(v)) {
      return Status::Error(where + ": " + names[i] + " is not finite");
    }
    values[i] = v;
  }
  return Status::Ok();
}

template <typename Fn>
Status ReadTable(const std::string& path, const std::vector<const char*>& names,
                 const Fn& on_record) {
  std::ifstream in;
  Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  LineReader reader(in);
  std::vector<double> values(names.size());
  double last_time = -std::numeric_limits<double>::infinity();
  while (reader.Next()) {
    const std::string where = Where(path, reader.line_number());
    s = ParseRecord(where, reader.tokens(), names, values.data());
    if (!s.ok()) return s;
    if (std::string(names[0]) == "time") {
      if (values[0] < last_time) {
        return Status::Error(where + ": time goes backwards");
      }
      last_time = values[0];
    }
    s = on_record(where, values);
    if (!s.ok()) return s;
  }
  if (reader.read_error()) return Status::Error(path + ": read error");
  return Status::Ok();
}

}  // namespace

bool LooksLikeMrclam(const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  return fs::is_directory(folder, ec) &&
         fs::exists(fs::path(folder) / "Barcodes.dat", ec) &&
         fs::exists(fs::path(folder) / "Robot1_Odometry.dat", ec);
}

Status ReadMrclam(const std::string& folder, MrclamDataset* dataset) {
  namespace fs = std::filesystem;
  MrclamDataset out;
  out.folder = folder;
  const auto path = [&](const std::string& name) {
    return (fs::path(folder) / name).string();
  };
  std::map<int, int> subject_of_barcode;
  Status s = ReadTable(
      path("Barcodes.dat"), {"subject", "barcode"},
      [&](const std::string& where, const std::vector<double>& v) {
        const int subject = static_cast<int>(v[0]);
        const int barcode = static_cast<int>(v[1]);
        if (subject != v[0] || barcode != v[1] || subject < 1) {
          return Status::Error(
              where + ": subject and barcode must be positive integers");
        }
        if (!subject_of_barcode.emplace(barcode, subject).second) {
          return Status::Error(where + ": barcode " + std::to_string(barcode) +
                               " listed twice");
        }
        return Status::Ok();
      });
  if (!s.ok()) return s;
  s = ReadTable(path("Landmark_Groundtruth.dat"),
                {"subject", "x", "y", "sigma_x", "sigma_y"},
                [&](const std::string& where, const std::vector<double>& v) {
                  const int subject = static_cast<int>(v[0]);
                  if (subject != v[0] || subject <= kNumRobots) {
                    return Status::Error(where +
                                         ": landmark subject must be an "
                                         "integer > 5 (1-5 are the robots)");
                  }
                  out.landmarks[subject] = Eigen::Vector2d(v[1], v[2]);
                  return Status::Ok();
                });
  if (!s.ok()) return s;
  for (int r = 1; r <= kNumRobots; ++r) {
    MrclamRobotLog log;
    log.robot = r;
    const std::string prefix = "Robot" + std::to_string(r) + "_";
    s = ReadTable(path(prefix + "Odometry.dat"), {"time", "v", "omega"},
                  [&](const std::string&, const std::vector<double>& v) {
                    log.odometry.push_back({v[0], v[1], v[2]});
                    return Status::Ok();
                  });
    if (!s.ok()) return s;
    s = ReadTable(path(prefix + "Groundtruth.dat"), {"time", "x", "y", "theta"},
                  [&](const std::string&, const std::vector<double>& v) {
                    log.groundtruth.push_back(
                        {v[0], Eigen::Vector3d(v[1], v[2], WrapAngle(v[3]))});
                    return Status::Ok();
                  });
    if (!s.ok()) return s;
    s = ReadTable(
        path(prefix + "Measurement.dat"),
        {"time", "barcode", "range", "bearing"},
        [&](const std::string& where, const std::vector<double>& v) {
          const int barcode = static_cast<int>(v[1]);
          if (barcode != v[1]) {
            return Status::Error(where + ": barcode must be an integer");
          }
          if (!(v[2] > 0)) {
            return Status::Error(where + ": range must be positive");
          }
          auto it = subject_of_barcode.find(barcode);
          if (it == subject_of_barcode.end() ||
              (it->second > kNumRobots && !out.landmarks.count(it->second))) {
            ++log.dropped_unknown_barcodes;
          } else if (it->second <= kNumRobots) {
            ++log.dropped_robot_measurements;  // another robot: not a landmark
          } else {
            log.measurements.push_back(
                {v[0], it->second, v[2], WrapAngle(v[3])});
          }
          return Status::Ok();
        });
    if (!s.ok()) return s;
    if (log.odometry.size() < 2 || log.groundtruth.size() < 2) {
      return Status::Error(
          path(prefix + "Odometry.dat") + ": robot " + std::to_string(r) +
          " needs at least two odometry and ground-truth rows");
    }
    out.robots.push_back(std::move(log));
  }
  *dataset = std::move(out);
  return Status::Ok();
}

bool InterpolateGroundtruth(const std::vector<MrclamPose>& gt, double t,
                            double max_gap_s, Eigen::Vector3d* pose) {
  if (gt.empty() || t < gt.front().t || t > gt.back().t) return false;
  auto it = std::lower_bound(
      gt.begin(), gt.end(), t,
      [](const MrclamPose& p, double time) { return p.t < time; });
  if (it == gt.begin()) {
    *pose = it->pose;
    return true;
  }
  const MrclamPose& b = *it;
  const MrclamPose& a = *(it - 1);
  if (b.t - a.t > max_gap_s) return false;
  const double w = b.t > a.t ? (t - a.t) / (b.t - a.t) : 0.0;
  *pose = a.pose + w * (b.pose - a.pose);
  (*pose)(2) = WrapAngle(a.pose(2) + w * WrapAngle(b.pose(2) - a.pose(2)));
  return true;
}

namespace {

// The run's time span: odometry covered by ground truth.
void Span(const MrclamRobotLog& log, double max_seconds, double* t0,
          double* t1) {
  *t0 = std::max(log.odometry.front().t, log.groundtruth.front().t);
  *t1 = std::min(log.odometry.back().t, log.groundtruth.back().t);
  if (max_seconds > 0) *t1 = std::min(*t1, *t0 + max_seconds);
}

// Controls between times a and b (odometry sample i holds from t_i until
// t_{i+1}; the last one until b). *cursor: the last sample with t <= a.
void ControlsBetween(const std::vector<MrclamOdometry>& odo, double a, double b,
                     size_t* cursor, std::vector<UnicycleControl>* out) {
  while (*cursor + 1 < odo.size() && odo[*cursor + 1].t <= a) ++*cursor;
  double t = a;
  for (size_t i = *cursor; i < odo.size() && t < b; ++i) {
    const double end = i + 1 < odo.size() ? std::min(b, odo[i + 1].t) : b;
    if (end > t) {
      UnicycleControl u;
      u.v_mps = odo[i].v;
      u.omega_radps = odo[i].omega;
      u.dt_s = end - t;
      out->push_back(u);
      t = end;
    }
  }
}

}  // namespace

Status MrclamRobotRun(const MrclamDataset& dataset, int robot_index,
                      const MrclamRunOptions& options, MrclamRun* run) {
  if (robot_index < 0 ||
      robot_index >= static_cast<int>(dataset.robots.size())) {
    return Status::Error("MRCLAM: no robot index " +
                         std::to_string(robot_index));
  }
  if (!(options.sigma_range_m > 0 && options.sigma_bearing_rad > 0 &&
        options.max_pose_interval_s > 0)) {
    return Status::Error(
        "MRCLAM run options: sigmas and pose interval must be positive");
  }
  const MrclamRobotLog& log = dataset.robots[robot_index];
  double t0 = 0, t1 = 0;
  Span(log, options.max_seconds, &t0, &t1);
  if (!(t1 > t0)) {
    return Status::Error(dataset.folder + ": robot " +
                         std::to_string(log.robot) +
                         ": odometry and ground truth do not overlap");
  }
  MrclamRun out;
  out.graph.source = dataset.folder + " robot " + std::to_string(log.robot);
  // Pose times: t0, every distinct measurement time in (t0, t1], and fill-ins.
  std::vector<double> times = {t0};
  for (const MrclamMeasurement& m : log.measurements) {
    if (m.t <= t0 || m.t > t1) continue;
    while (m.t - times.back() > options.max_pose_interval_s) {
      times.push_back(times.back() + options.max_pose_interval_s);
    }
    if (m.t > times.back()) times.push_back(m.t);
  }
  while (t1 - times.back() > options.max_pose_interval_s) {
    times.push_back(times.back() + options.max_pose_interval_s);
  }
  Eigen::Matrix2d rb_information = Eigen::Matrix2d::Zero();
  rb_information(0, 0) = 1.0 / (options.sigma_range_m * options.sigma_range_m);
  rb_information(1, 1) =
      1.0 / (options.sigma_bearing_rad * options.sigma_bearing_rad);
  size_t cursor = 0, mi = 0;
  std::map<LandmarkId, bool> added;
  for (size_t k = 0; k < times.size(); ++k) {
    PoseVertex v;
    v.id = static_cast<PoseId>(k);
    Eigen::Vector3d ref;
    const bool has_ref = InterpolateGroundtruth(
        log.groundtruth, times[k], options.max_groundtruth_gap_s, &ref);
    if (k == 0) {
      if (!has_ref) {
        return Status::Error(out.graph.source +
                             ": no ground truth at the start");
      }
      v.has_initial = true;
      v.initial = ref;
    }
    out.graph.poses.push_back(v);
    out.reference.push_back(
        has_ref ? ref
                : Eigen::Vector3d::Constant(
                      std::numeric_limits<double>::quiet_NaN()));
    out.pose_times.push_back(times[k]);
    std::vector<UnicycleControl> controls;
    if (k > 0) {
      ControlsBetween(log.odometry, times[k - 1], times[k], &cursor, &controls);
      if (controls.empty()) {
        return Status::Error(out.graph.source + ": no odometry between " +
                             std::to_string(times[k - 1]) + " and " +
                             std::to_string(times[k]));
      }
      RelativePoseWithCovariance odo =
          IntegrateOdometry(controls, options.odometry_noise);
      // A segment in which the robot stands still (v = omega = 0 reported)
      // gets no stabilising noise (eq. 5.21), so Lambda has no lateral
      // variance and no information matrix: give it Q = q I dt as if moving.
      const double floor = 1e-12 + 1e-9 * odo.covariance.trace();
      if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(odo.covariance)
              .eigenvalues()
              .minCoeff() < floor) {
        double dt = 0;
        for (const UnicycleControl& u : controls) dt += u.dt_s;
        odo.covariance +=
            std::max(options.odometry_noise.stabilising_noise_per_s * dt,
                     1e-12) *
            Eigen::Matrix3d::Identity();
      }
      Status spd = ValidateSpd<3>(odo.covariance, "odometry covariance");
      if (!spd.ok()) {
        return Status::Error(out.graph.source + ": pose " + std::to_string(k) +
                             ": " + spd.message() +
                             " (is the odometry noise zero?)");
      }
      Edge e;
      e.kind = EdgeKind::kRelativePose;
      e.pose = static_cast<PoseId>(k - 1);
      e.other = static_cast<PoseId>(k);
      e.measurement = odo.T_a_b;
      e.information = RelativePoseFactorInformation(odo);
      out.graph.edges.push_back(e);
    }
    out.controls.push_back(std::move(controls));
    // Measurements at exactly this time.
    while (mi < log.measurements.size() && log.measurements[mi].t < times[k])
      ++mi;
    std::map<LandmarkId, bool> seen_now;
    for (; mi < log.measurements.size() && log.measurements[mi].t == times[k];
         ++mi) {
      const MrclamMeasurement& m = log.measurements[mi];
      const LandmarkId lid = m.subject;
      if (seen_now[lid]) continue;  // a duplicate row: keep the first
      seen_now[lid] = true;
      if (!added[lid]) {
        added[lid] = true;
        LandmarkVertex lv;
        lv.id = lid;
        out.graph.landmarks.push_back(lv);
      }
      Edge e;
      e.kind = EdgeKind::kRangeBearing;
      e.pose = static_cast<PoseId>(k);
      e.other = lid;
      e.measurement = Eigen::Vector3d(m.range, m.bearing, 0.0);
      e.information.topLeftCorner<2, 2>() = rb_information;
      out.graph.edges.push_back(e);
    }
  }
  *run = std::move(out);
  return Status::Ok();
}

Status EstimateMrclamNoise(const MrclamDataset& dataset, double window_s,
                           MrclamNoiseEstimate* estimate) {
  if (!(window_s > 0)) return Status::Error("window must be positive");
  MrclamNoiseEstimate out;
  double sum_v = 0, sum_w = 0;
  std::vector<double> dr, db;
  for (const MrclamRobotLog& log : dataset.robots) {
    double t0 = 0, t1 = 0;
    Span(log, 0.0, &t0, &t1);
    size_t cursor = 0;
    for (double a = t0; a + window_s <= t1; a += window_s) {
      const double b = a + window_s;
      Eigen::Vector3d ga, gb;
      if (!InterpolateGroundtruth(log.groundtruth, a, 0.25, &ga) ||
          !InterpolateGroundtruth(log.groundtruth, b, 0.25, &gb)) {
        continue;
      }
      std::vector<UnicycleControl> controls;
      ControlsBetween(log.odometry, a, b, &cursor, &controls);
      if (controls.empty()) continue;
      double sum_dt2 = 0;
      for (const UnicycleControl& u : controls) sum_dt2 += u.dt_s * u.dt_s;
      const Eigen::Vector3d odo =
          IntegrateOdometry(controls, UnicycleNoise()).T_a_b;
      const Eigen::Vector3d truth = Between<double>(ga, gb);
      // Forward error along the travelled direction, heading error.
      const double forward = truth.head<2>().norm() > 1e-6
                                 ? (truth.head<2>() - odo.head<2>())
                                       .dot(truth.head<2>().normalized())
                                 : (truth.head<2>() - odo.head<2>()).norm();
      const double heading = WrapAngle(truth(2) - odo(2));
      sum_v += forward * forward / sum_dt2;
      sum_w += heading * heading / sum_dt2;
      ++out.odometry_windows;
    }
    for (const MrclamMeasurement& m : log.measurements) {
      Eigen::Vector3d g;
      if (!InterpolateGroundtruth(log.groundtruth, m.t, 0.25, &g)) continue;
      const Eigen::Vector2d h = ObserveRangeBearing<double>(
          g, Eigen::Vector2d(dataset.landmarks.at(m.subject)));
      dr.push_back(m.range - h(0));
      db.push_back(WrapAngle(m.bearing - h(1)));
    }
  }
  if (out.odometry_windows < 10 || dr.size() < 10) {
    return Status::Error(
        dataset.folder +
        ": too little overlap with ground truth to estimate noise");
  }
  out.sigma_v_mps = std::sqrt(sum_v / out.odometry_windows);
  out.sigma_omega_radps = std::sqrt(sum_w / out.odometry_windows);
  auto rms = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return std::sqrt(s / v.size());
  };
  auto mad = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const double med = v[v.size() / 2];
    for (double& x : v) x = std::abs(x - med);
    std::sort(v.begin(), v.end());
    return 1.4826 * v[v.size() / 2];
  };
  out.sigma_range_m = rms(dr);
  out.sigma_bearing_rad = rms(db);
  out.mad_sigma_range_m = mad(dr);
  out.mad_sigma_bearing_rad = mad(db);
  out.measurements = static_cast<int>(dr.size());
  *estimate = out;
  return Status::Ok();
}

}  // namespace splam
