// Readers for real 2D laser logs (see ../shared/datasets/README.md):
//   CARMEN  FLASER/ODOM text logs, plain or gzip-compressed (.gz). The Radish
//           "corrected" logs carry GMapping-corrected poses, not raw odometry:
//           every record's pose is marked as a REFERENCE (has_reference), and
//           the FLASER odometry fields (equal to the corrected pose in these
//           files) are the record's `odometry`.
//           Beams: N over 180 degrees from -90 deg, step 1 deg for N = 180/181
//           and 0.5 deg for N = 360/361 (pi/(N-1) for odd N, pi/N for even N).
//           Readings >= the PARAM robot_front_laser_max (80.99 m when absent
//           minus 0.5 m) are "no return".
//   Duke    DP-SLAM loop5.log: "Odometry x y theta" followed by
//           "Laser 181 r_1 ... r_181" (1 deg steps, -90..90 deg; ranges
//           >= 7.95 m unusable). Raw wheel odometry; no reference. The
//           laser sits 0.40 m ahead of the odometry's pivot
//           (T_robot_sensor), as DP-SLAM's own motion model has it
//           (ThisRobot.h TURN_RADIUS: "the displacement of the sensor from
//           the robot's center of rotation"). The data agree: matched by
//           ICP with the laser at the pivot, the steps of the log's first
//           turn in place (scans 1-14 of `splam lines`, 10-16 deg each)
//           move the laser sideways by 2-13 cm (about 8 cm per 13 deg, a
//           lever of about 0.35 m); with 0.40 m, by at most 2 cm.
//           Timing: a scan lags its Odometry line by about a third of a
//           record, so its pose is the log's odometry interpolated 1/3 of
//           the way back to the previous Odometry line (x, y and the wrapped
//           heading; record 0 keeps its own). Evidence (`splam lines`,
//           2026-12-22, laser at 0.40 m): in that turn, ICP turns 6.8 deg in
//           the first step, where the odometry turns 10.5, and 7.6 deg in
//           the last, where it turns 3.2; over the 237 matched pairs the RMS
//           of ICP's rotation minus the odometry's is 0.84 deg at lag 0,
//           0.68-0.76 at lags 0.25-0.4, 0.88 at 0.5 and 1.00 at 1; and the
//           returns at dead reckoning hit 11914 5 cm cells at lag 0 against
//           11210-11284 at lags 0.25-0.4.
//   Mines   BreezySLAM exp1/exp2.dat: per line timestamp [us], unused,
//           left and right cumulative wheel ticks, 20 unused fields, 682
//           Hokuyo ranges [mm] (index i at -120 deg + i * 240 deg / 681; 0 and
//           values < 20 mm are no return), optional trailing field. Odometry as
//           BreezySLAM's WheeledRobot: wheel angles a = ticks * pi / 2000 rad,
//           wheel radius r = 77 mm, half axle h = 165 mm, ds = r (da_L + da_R),
//           dtheta = r (da_R - da_L) / h; the laser sits 145 mm ahead of the
//           centre (T_robot_sensor); the 70 beams at each edge are dropped.
//           Timing: the scan of line k lags the ticks of its own line by 1.5
//           lines, so it is paired with the mean of the ticks of lines k - 1
//           and k - 2 (line 0's for k < 2). Aligning every consecutive pair
//           of exp1 by brute force, the rotation error of the odometry
//           against the scans is 2.16 deg RMS with the ticks of line k
//           (185 of 752 pairs off by > 2 deg or 5 cm), 1.17 deg with line
//           k - 1 (83) and 0.71 deg with this mean (21); the minimum over
//           fractional lags is at 1.5. At the end of a turn the ticks stop
//           turning at line 588 while the scans turn -8.5, -10.5, -3 deg more.
//           De-skew: the URG-04LX sweeps once per line (10 Hz) in beam order,
//           so the 542 kept beams, 541 steps apart, span 541/1024 of a line;
//           beam i is moved from the sensor pose at its own time,
//           (i / 541 - 1/2) of that span from the scan's, into the scan's
//           sensor frame, with that fraction of the odometry's motion from
//           the previous record
//           (ranges and bearings change; no-returns stay). Evidence (exp1,
//           `splam lines`, 2026-12-22): scan matches disagreeing with the
//           odometry 17 of 188 without, 14 of 189 with, 23 of 187 sweeping
//           the other way; 5 cm cells hit 7062, 6798 and 7429.
// gzip: the .gz files are decompressed by running `gzip -dc` (popen): zlib is
// not a dependency of the Debian stack splam builds on, and every Debian
// system has gzip. A missing gzip or a corrupt file is a clear error.
// Every parse error names "file:line:" and what was expected (an error about
// the whole input, e.g. "no FLASER lines", names the last line). Rejected:
// num_readings outside [2, 10000], negative ranges (all three formats), a
// CARMEN PARAM robot_front_laser_max <= 0.52 m (no range would be valid),
// Mines wheel ticks whose dead-reckoned pose overflows.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/laser_scan.h"
#include "factors/status.h"

namespace splam {

struct LaserLogRecord {
  Eigen::Vector3d odometry = Eigen::Vector3d::Zero();  ///< odometry frame pose.
  bool has_reference = false;
  Eigen::Vector3d reference = Eigen::Vector3d::Zero();  ///< corrected pose.
  double time_s = 0.0;
  int source_line = 0;
  LaserScan scan;
};

struct LaserLog {
  std::string source;
  std::string format;  ///< "carmen", "duke" or "mines".
  std::vector<LaserLogRecord> records;
};

/// The readers of a file (gzip-decompressed when the name ends in .gz).
Status ReadCarmenLog(const std::string& path, LaserLog* log);
Status ReadDukeLog(const std::string& path, LaserLog* log);
Status ReadMinesLog(const std::string& path, LaserLog* log);
/// format: "auto" (by content: FLASER / Odometry+Laser / 700-field lines),
/// "carmen", "duke" or "mines".
Status ReadLaserLog(const std::string& path, const std::string& format,
                    LaserLog* log);

/// The same readers on text in memory; `source` names the input in errors
/// ("source:line: ...") and is LaserLog::source. ReadLaserLog(path, format)
/// is ParseLaserLog(the file's text, path, format); "auto" detects the
/// format from the first 200 lines (a .gz file is CARMEN).
Status ParseCarmenLog(const std::string& text, const std::string& source,
                      LaserLog* log);
Status ParseDukeLog(const std::string& text, const std::string& source,
                    LaserLog* log);
Status ParseMinesLog(const std::string& text, const std::string& source,
                     LaserLog* log);
Status ParseLaserLog(const std::string& text, const std::string& source,
                     const std::string& format, LaserLog* log);
/// "carmen", "duke" or "mines" from the first 200 lines of `text`; an error
/// "source:line: cannot tell the log format ..." otherwise.
Status DetectLaserLogFormat(const std::string& text, const std::string& source,
                            std::string* format);

/// The whole file as text (gzip-decompressed when the name ends in .gz).
Status ReadMaybeGzipped(const std::string& path, std::string* text);

}  // namespace splam
