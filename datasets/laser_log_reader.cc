#include "datasets/laser_log_reader.h"

#include <sys/wait.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "datasets/internal/text_parser.h"
#include "factors/angle.h"
#include "factors/se2.h"

namespace splam {
namespace {

using internal::Quote;
using internal::Where;

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Shell single-quoting: ' -> '\''.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

Status Number(const std::string& where, std::string_view tag,
              std::string_view token, const char* what, double* value) {
  const std::vector<std::string_view> tokens = {tag, token};
  int64_t ids[1];
  return internal::ParseFields(where, tokens, {what}, 0, ids, value);
}

// CARMEN range limits: readings >= robot_front_laser_max - 0.5 m are "no
// return", readings below 0.02 m too.
constexpr double kCarmenMaxRangeMargin = 0.5;
constexpr double kCarmenMinRange = 0.02;

// num_readings of a FLASER or Laser line: an integer in [2, 10000]. Checked on
// the double, before any cast to int.
bool IsReadingCount(double count) {
  return count >= 2 && count <= 10000 && count == std::floor(count);
}

// "source:line" of the last line read, for errors about the whole input.
std::string AtEnd(const std::string& source,
                  const internal::LineReader& reader) {
  return Where(source, std::max(1, reader.line_number()));
}

}  // namespace

Status ReadMaybeGzipped(const std::string& path, std::string* text) {
  if (!EndsWith(path, ".gz")) {
    std::ifstream in;
    Status s = internal::OpenForReading(path, &in);
    if (!s.ok()) return s;
    std::stringstream buffer;
    buffer << in.rdbuf();
    *text = buffer.str();
    return Status::Ok();
  }
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) {
      return Status::Error("cannot open '" + path +
                           "': " + std::strerror(errno));
    }
  }
  const std::string command =
      "gzip -dc -- " + ShellQuote(path) + " 2>/dev/null";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return Status::Error("cannot run gzip to decompress '" + path +
                         "': " + std::strerror(errno));
  }
  std::string out;
  char buffer[1 << 16];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0)
    out.append(buffer, n);
  const int status = pclose(pipe);
  if (status != 0) {
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return Status::Error("cannot decompress '" + path +
                         "': `gzip -dc` exited with " + std::to_string(code) +
                         (code == 127 ? " (gzip is not installed)"
                                      : " (not a valid gzip file?)"));
  }
  *text = std::move(out);
  return Status::Ok();
}

Status ParseCarmenLog(const std::string& text, const std::string& path,
                      LaserLog* log) {
  Status s;
  std::istringstream in(text);
  internal::LineReader reader(in);
  LaserLog out;
  out.source = path;
  out.format = "carmen";
  double max_range = 80.99;
  while (reader.Next()) {
    const auto& t = reader.tokens();
    const std::string where = Where(path, reader.line_number());
    if (t[0] == "PARAM" && t.size() >= 3 &&
        (t[1] == "robot_front_laser_max" || t[1] == "laser_front_laser_max")) {
      double v;
      s = Number(where, t[0], t[2], "value", &v);
      if (!s.ok()) return s;
      // Readings >= max - 0.5 m are "no return"; that limit must stay above
      // the 0.02 m minimum range, or every beam silently becomes no return.
      if (!(v > kCarmenMinRange + kCarmenMaxRangeMargin)) {
        return Status::Error(
            where + ": PARAM " + std::string(t[1]) +
            " must be a range > 0.52 m (readings >= it - 0.5 m are no "
            "return, and the minimum range is 0.02 m), got " +
            Quote(t[2]));
      }
      max_range = v;
      continue;
    }
    if (t[0] != "FLASER") continue;  // ODOM, NEFF, PARAM, SYNC, ... unused
    double count;
    if (t.size() < 2) return Status::Error(where + ": truncated FLASER line");
    s = Number(where, t[0], t[1], "num_readings", &count);
    if (!s.ok()) return s;
    // Range-checked before the cast: a double outside int's range is
    // undefined behaviour in static_cast<int>.
    if (!IsReadingCount(count)) {
      return Status::Error(
          where +
          ": FLASER num_readings must be an integer in [2, 10000], got " +
          Quote(t[1]));
    }
    const int n = static_cast<int>(count);
    // FLASER n r_1..r_n x y theta odom_x odom_y odom_theta ipc_time host
    // log_time
    if (static_cast<int>(t.size()) < 2 + n + 6) {
      return Status::Error(where + ": truncated FLASER line: expected " +
                           std::to_string(n) +
                           " ranges and 6 pose fields, got " +
                           std::to_string(t.size() - 2) + " fields");
    }
    LaserLogRecord r;
    r.source_line = reader.line_number();
    r.scan.ranges_m.resize(n);
    r.scan.bearings_rad.resize(n);
    const double step = (n % 2 == 1) ? kPi / (n - 1) : kPi / n;
    for (int i = 0; i < n; ++i) {
      s = Number(where, t[0], t[2 + i],
                 ("range " + std::to_string(i + 1)).c_str(),
                 &r.scan.ranges_m[i]);
      if (!s.ok()) return s;
      if (r.scan.ranges_m[i] < 0) {
        return Status::Error(where + ": negative range " + Quote(t[2 + i]));
      }
      r.scan.bearings_rad[i] = -kPi / 2 + step * i;
    }
    r.scan.max_range_m = max_range - kCarmenMaxRangeMargin;
    r.scan.min_range_m = kCarmenMinRange;
    double v[6];
    const char* names[6] = {"x",      "y",      "theta",
                            "odom_x", "odom_y", "odom_theta"};
    for (int i = 0; i < 6; ++i) {
      s = Number(where, t[0], t[2 + n + i], names[i], &v[i]);
      if (!s.ok()) return s;
    }
    r.has_reference = true;
    r.reference = Eigen::Vector3d(v[0], v[1], WrapAngle(v[2]));
    r.odometry = Eigen::Vector3d(v[3], v[4], WrapAngle(v[5]));
    if (static_cast<int>(t.size()) > 2 + n + 6) {
      double time;
      if (Number(where, t[0], t[2 + n + 6], "ipc_time", &time).ok())
        r.time_s = time;
    }
    out.records.push_back(std::move(r));
  }
  if (reader.read_error()) return Status::Error(path + ": read error");
  if (out.records.empty()) {
    return Status::Error(AtEnd(path, reader) + ": no FLASER lines");
  }
  *log = std::move(out);
  return Status::Ok();
}

// The fraction of a record by which a Duke scan lags its Odometry line.
constexpr double kDukeScanLag = 1.0 / 3.0;

Status ParseDukeLog(const std::string& text, const std::string& path,
                    LaserLog* log) {
  Status s;
  std::istringstream in(text);
  internal::LineReader reader(in);
  LaserLog out;
  out.source = path;
  out.format = "duke";
  bool have_odometry = false;
  Eigen::Vector3d odometry = Eigen::Vector3d::Zero();
  while (reader.Next()) {
    const auto& t = reader.tokens();
    const std::string where = Where(path, reader.line_number());
    if (t[0] == "Odometry") {
      int64_t ids[1];
      double v[3];
      s = internal::ParseFields(where, t, {"x", "y", "theta"}, 0, ids, v);
      if (!s.ok()) return s;
      odometry = Eigen::Vector3d(v[0], v[1], WrapAngle(v[2]));
      have_odometry = true;
    } else if (t[0] == "Laser") {
      if (!have_odometry) {
        return Status::Error(where +
                             ": Laser line without a preceding Odometry line");
      }
      double count;
      if (t.size() < 2) return Status::Error(where + ": truncated Laser line");
      s = Number(where, t[0], t[1], "num_readings", &count);
      if (!s.ok()) return s;
      if (!IsReadingCount(count)) {  // before the cast, as for CARMEN
        return Status::Error(
            where +
            ": Laser num_readings must be an integer in [2, 10000], "
            "got " +
            Quote(t[1]));
      }
      const int n = static_cast<int>(count);
      if (static_cast<int>(t.size()) != 2 + n) {
        return Status::Error(where + ": Laser line: expected " +
                             std::to_string(n) + " ranges, got " +
                             std::to_string(t.size() - 2));
      }
      LaserLogRecord r;
      r.source_line = reader.line_number();
      r.odometry = odometry;
      r.scan.ranges_m.resize(n);
      r.scan.bearings_rad.resize(n);
      for (int i = 0; i < n; ++i) {
        s = Number(where, t[0], t[2 + i],
                   ("range " + std::to_string(i + 1)).c_str(),
                   &r.scan.ranges_m[i]);
        if (!s.ok()) return s;
        if (r.scan.ranges_m[i] < 0) {
          return Status::Error(where + ": negative range " + Quote(t[2 + i]));
        }
        r.scan.bearings_rad[i] = -kPi / 2 + kPi * i / (n - 1);
      }
      r.scan.max_range_m = 7.95;
      r.scan.min_range_m = 0.02;
      // DP-SLAM's TURN_RADIUS (file comment of laser_log_reader.h).
      r.scan.T_robot_sensor = Eigen::Vector3d(0.40, 0.0, 0.0);
      out.records.push_back(std::move(r));
      have_odometry = false;
    } else {
      return Status::Error(where + ": unknown record " + Quote(t[0]) +
                           " (expected Odometry or Laser)");
    }
  }
  if (reader.read_error()) return Status::Error(path + ": read error");
  if (out.records.empty()) {
    return Status::Error(AtEnd(path, reader) + ": no Laser lines");
  }
  // The scan lags its Odometry line by a third of a record (file comment of
  // laser_log_reader.h): its pose is interpolated that far back towards the
  // previous Odometry line (the first record keeps its own).
  for (size_t k = out.records.size(); k-- > 1;) {
    const Eigen::Vector3d& before = out.records[k - 1].odometry;
    Eigen::Vector3d& at = out.records[k].odometry;
    Eigen::Vector3d v = (1.0 - kDukeScanLag) * at + kDukeScanLag * before;
    v(2) = WrapAngle(at(2) + kDukeScanLag * WrapAngle(before(2) - at(2)));
    if (!v.allFinite()) {
      return Status::Error(
          Where(path, out.records[k].source_line - 1) +
          ": Odometry out of range: the scan's pose, interpolated from this "
          "and the previous Odometry line, is not finite");
    }
    at = v;
  }
  *log = std::move(out);
  return Status::Ok();
}

Status ParseMinesLog(const std::string& text, const std::string& path,
                     LaserLog* log) {
  Status s;
  std::istringstream in(text);
  internal::LineReader reader(in);
  LaserLog out;
  out.source = path;
  out.format = "mines";
  constexpr int kBeams = 682, kFirstRange = 24, kSkip = 70;
  constexpr double kWheelRadius = 0.077, kHalfAxle = 0.165;
  // The URG-04LX turns once per line (10 Hz) in 1024 steps; the kept beams
  // kSkip .. kBeams - kSkip - 1 (542 beams) are 541 of them apart.
  constexpr double kSweepSpan = (kBeams - 2.0 * kSkip - 1.0) / 1024.0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  // The scan of line k goes with the mean of the ticks of lines k - 1 and
  // k - 2 (lines 0 and 1: line 0's), see the header.
  std::vector<double> lefts, rights;
  std::vector<std::string> tokens;
  double prev_left = 0, prev_right = 0;
  while (reader.Next()) {
    const auto& t = reader.tokens();
    const std::string where = Where(path, reader.line_number());
    if (t.size() < static_cast<size_t>(kFirstRange + kBeams) ||
        t.size() > static_cast<size_t>(kFirstRange + kBeams + 1)) {
      return Status::Error(
          where + ": expected " + std::to_string(kFirstRange + kBeams) +
          " or " + std::to_string(kFirstRange + kBeams + 1) +
          " fields (timestamp, unused, left ticks, right ticks, 20 "
          "unused, 682 ranges [mm]), got " +
          std::to_string(t.size()));
    }
    double time_us, raw_left, raw_right;
    if (!(s = Number(where, "scan", t[0], "timestamp", &time_us)).ok())
      return s;
    if (!(s = Number(where, "scan", t[2], "left_ticks", &raw_left)).ok())
      return s;
    if (!(s = Number(where, "scan", t[3], "right_ticks", &raw_right)).ok())
      return s;
    lefts.push_back(raw_left);
    rights.push_back(raw_right);
    tokens.push_back(std::string(t[2]) + "/" + std::string(t[3]));
    const size_t k = lefts.size() - 1;
    const double left = k < 2 ? lefts[0] : 0.5 * (lefts[k - 1] + lefts[k - 2]);
    const double right =
        k < 2 ? rights[0] : 0.5 * (rights[k - 1] + rights[k - 2]);
    if (k >= 2) {
      const double dl = (left - prev_left) * kPi / 2000.0 * kWheelRadius;
      const double dr = (right - prev_right) * kPi / 2000.0 * kWheelRadius;
      // BreezySLAM's WheeledRobot: dxy = r (dL + dR), dtheta = r / h (dR - dL)
      // with the wheel angles from ticks * 180 / 2000 degrees.
      const double ds = dl + dr;
      const double dtheta = (dr - dl) / kHalfAxle;
      const double mid = pose(2) + 0.5 * dtheta;
      const Eigen::Vector3d next(pose(0) + ds * std::cos(mid),
                                 pose(1) + ds * std::sin(mid),
                                 WrapAngle(pose(2) + dtheta));
      // Tick counts near +-1e308 overflow the mean, the difference or the
      // dead-reckoned pose (inf, then NaN).
      if (!std::isfinite(ds) || !std::isfinite(dtheta) || !next.allFinite()) {
        return Status::Error(
            where + ": wheel ticks out of range: left/right " +
            Quote(tokens[k - 2]) + " and " + Quote(tokens[k - 1]) +
            " (two lines before, whose mean goes with this line's scan); the "
            "dead-reckoned pose is not finite");
      }
      pose = next;
    }
    prev_left = left;
    prev_right = right;
    LaserLogRecord r;
    r.source_line = reader.line_number();
    r.time_s = time_us * 1e-6;
    r.odometry = pose;
    r.scan.T_robot_sensor = Eigen::Vector3d(0.145, 0.0, 0.0);
    r.scan.min_range_m = 0.02;
    r.scan.max_range_m = 6.0;
    for (int i = kSkip; i < kBeams - kSkip; ++i) {
      double mm;
      s = Number(where, "scan", t[kFirstRange + i],
                 ("range " + std::to_string(i + 1)).c_str(), &mm);
      if (!s.ok()) return s;
      if (mm < 0) {
        return Status::Error(where + ": negative range " +
                             Quote(t[kFirstRange + i]) + " (range " +
                             std::to_string(i + 1) + ", mm)");
      }
      r.scan.ranges_m.push_back(mm * 1e-3);
      r.scan.bearings_rad.push_back((-120.0 + i * 240.0 / 681.0) * kPi / 180.0);
    }
    out.records.push_back(std::move(r));
  }
  if (reader.read_error()) return Status::Error(path + ": read error");
  if (out.records.empty()) {
    return Status::Error(AtEnd(path, reader) + ": no scan lines");
  }
  // De-skew (header): beam i of a kept sweep was taken (i / (n - 1) - 1/2)
  // of kSweepSpan lines from the scan's own time; the robot's motion over
  // that time is that fraction of the motion from the previous line.
  for (size_t k = out.records.size(); k-- > 1;) {
    LaserScan& scan = out.records[k].scan;
    const Eigen::Vector3d motion =
        Between<double>(out.records[k - 1].odometry, out.records[k].odometry);
    const Eigen::Vector3d& T_rs = scan.T_robot_sensor;
    const int n = scan.size();
    for (int i = 0; i < n; ++i) {
      if (!scan.IsReturn(i)) continue;
      const double f = kSweepSpan * (static_cast<double>(i) / (n - 1) - 0.5);
      // The sensor at the beam's time, in the sensor frame at the scan's.
      const Eigen::Vector3d T_beam = Between<double>(
          T_rs, Compose<double>(Eigen::Vector3d(f * motion), T_rs));
      const Eigen::Vector2d q = TransformPoint<double>(T_beam, scan.Point(i));
      scan.ranges_m[i] = q.norm();
      scan.bearings_rad[i] = std::atan2(q.y(), q.x());
    }
  }
  *log = std::move(out);
  return Status::Ok();
}

Status DetectLaserLogFormat(const std::string& text, const std::string& source,
                            std::string* format) {
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  for (int i = 0; i < 200 && std::getline(in, line); ++i) {
    ++line_number;
    if (line.rfind("FLASER", 0) == 0 || line.rfind("PARAM", 0) == 0 ||
        line.rfind("ODOM", 0) == 0 || line.rfind("#", 0) == 0) {
      if (line.rfind("FLASER", 0) == 0 || line.rfind("ODOM", 0) == 0) {
        *format = "carmen";
        return Status::Ok();
      }
      continue;
    }
    if (line.rfind("Odometry", 0) == 0 || line.rfind("Laser", 0) == 0) {
      *format = "duke";
      return Status::Ok();
    }
    std::istringstream tokens(line);
    int n = 0;
    std::string tok;
    while (tokens >> tok) ++n;
    if (n >= 706) {
      *format = "mines";
      return Status::Ok();
    }
    if (n > 0) break;
  }
  return Status::Error(
      Where(source, std::max(1, line_number)) +
      ": cannot tell the log format (no FLASER, Odometry/Laser or "
      "706-field lines); pass --format");
}

Status ParseLaserLog(const std::string& text, const std::string& source,
                     const std::string& format, LaserLog* log) {
  std::string f = format;
  if (f == "auto") {
    Status s = DetectLaserLogFormat(text, source, &f);
    if (!s.ok()) return s;
  }
  if (f == "carmen") return ParseCarmenLog(text, source, log);
  if (f == "duke") return ParseDukeLog(text, source, log);
  if (f == "mines") return ParseMinesLog(text, source, log);
  return Status::Error("unknown laser log format '" + format +
                       "' (expected auto, carmen, duke or mines)");
}

Status ReadCarmenLog(const std::string& path, LaserLog* log) {
  return ReadLaserLog(path, "carmen", log);
}

Status ReadDukeLog(const std::string& path, LaserLog* log) {
  return ReadLaserLog(path, "duke", log);
}

Status ReadMinesLog(const std::string& path, LaserLog* log) {
  return ReadLaserLog(path, "mines", log);
}

Status ReadLaserLog(const std::string& path, const std::string& format,
                    LaserLog* log) {
  if (format != "auto" && format != "carmen" && format != "duke" &&
      format != "mines") {
    return Status::Error("unknown laser log format '" + format +
                         "' (expected auto, carmen, duke or mines)");
  }
  std::string text;
  Status s = ReadMaybeGzipped(path, &text);
  if (!s.ok()) return s;
  // Radish's compressed logs are CARMEN.
  const std::string f =
      format == "auto" && EndsWith(path, ".gz") ? "carmen" : format;
  return ParseLaserLog(text, path, f, log);
}

}  // namespace splam
