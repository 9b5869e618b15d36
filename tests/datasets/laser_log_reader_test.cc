#include "datasets/laser_log_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "factors/angle.h"

namespace splam {
namespace {

std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("splam_" + name)).string();
  std::ofstream(path) << text;
  return path;
}

std::string Carmen(int n, const std::string& extra = "") {
  std::ostringstream os;
  os << "# CARMEN\nPARAM robot_front_laser_max 30.0\nODOM 0 0 0 0 0 0 1 h 1\n";
  os << "FLASER " << n;
  for (int i = 0; i < n; ++i) os << " " << (i == 3 ? 30.0 : 1.0 + 0.01 * i);
  os << " 1.5 2.5 0.25 1.5 2.5 0.25 12.5 host 12.5" << extra << "\n";
  return os.str();
}

TEST(LaserLogReaderTest, ReadsCarmenFlaser) {
  LaserLog log;
  const std::string path = TempFile("a.log", Carmen(181));
  ASSERT_TRUE(ReadLaserLog(path, "auto", &log).ok());
  EXPECT_EQ(log.format, "carmen");
  ASSERT_EQ(log.records.size(), 1u);
  const LaserLogRecord& r = log.records[0];
  EXPECT_TRUE(r.has_reference);
  EXPECT_EQ(r.reference, Eigen::Vector3d(1.5, 2.5, 0.25));
  ASSERT_EQ(r.scan.size(), 181);
  EXPECT_NEAR(r.scan.bearings_rad[0], -kPi / 2, 1e-12);
  EXPECT_NEAR(r.scan.bearings_rad[180], kPi / 2, 1e-12);  // 1 deg steps
  EXPECT_FALSE(r.scan.IsReturn(3));  // at the sensor maximum
  EXPECT_TRUE(r.scan.IsReturn(4));
  EXPECT_EQ(r.source_line, 4);
  // 360 beams: 0.5 deg steps from -90 deg.
  ASSERT_TRUE(ReadCarmenLog(TempFile("b.log", Carmen(360)), &log).ok());
  EXPECT_NEAR(
      log.records[0].scan.bearings_rad[1] - log.records[0].scan.bearings_rad[0],
      kPi / 360, 1e-12);
}

TEST(LaserLogReaderTest, ReadsGzippedCarmen) {
  const std::string path = TempFile("c.log", Carmen(180));
  std::remove((path + ".gz").c_str());
  ASSERT_EQ(std::system(("gzip -k " + path).c_str()), 0);
  LaserLog log;
  Status s = ReadLaserLog(path + ".gz", "auto", &log);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(log.records.size(), 1u);
  EXPECT_EQ(log.records[0].scan.size(), 180);
  // Not gzip data: a clear error naming the file.
  const std::string bad = TempFile("bad.log.gz", "not gzip");
  s = ReadLaserLog(bad, "auto", &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot decompress '" + bad + "'"),
            std::string::npos)
      << s.message();
  s = ReadLaserLog("/nonexistent/x.log.gz", "auto", &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/x.log.gz"), std::string::npos);
}

TEST(LaserLogReaderTest, CarmenErrorsNameTheLine) {
  LaserLog log;
  Status s = ReadCarmenLog(TempFile("d.log", "FLASER 5 1 1 1\n"), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("d.log:1: truncated FLASER line"),
            std::string::npos)
      << s.message();
  std::string text = Carmen(181);
  text.replace(text.find("FLASER 181 1"), 12, "FLASER 181 x");
  s = ReadCarmenLog(TempFile("e.log", text), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find("e.log:4: FLASER field range 1 is not a number: 'x'"),
      std::string::npos)
      << s.message();
  s = ReadCarmenLog(TempFile("f.log", "ODOM 0 0 0\n"), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no FLASER lines"), std::string::npos);
}

TEST(LaserLogReaderTest, ReadsDukeAndReportsErrors) {
  std::ostringstream os;
  os << "Odometry 1 2 0.5\nLaser 181";
  for (int i = 0; i < 181; ++i) os << " 2.0";
  os << "\n";
  LaserLog log;
  ASSERT_TRUE(ReadLaserLog(TempFile("g.log", os.str()), "auto", &log).ok());
  EXPECT_EQ(log.format, "duke");
  ASSERT_EQ(log.records.size(), 1u);
  EXPECT_FALSE(log.records[0].has_reference);
  EXPECT_EQ(log.records[0].odometry, Eigen::Vector3d(1, 2, 0.5));
  EXPECT_NEAR(log.records[0].scan.bearings_rad[90], 0.0, 1e-12);
  // The laser 0.40 m ahead of the pivot (DP-SLAM's TURN_RADIUS).
  EXPECT_EQ(log.records[0].scan.T_robot_sensor, Eigen::Vector3d(0.4, 0, 0));
  // Each later scan lags its Odometry line by a third of a record: its pose
  // is a third of the way back to the previous one, the heading the short
  // way round (from -3.0 towards 3.0 is -0.28 rad, not +6).
  std::ostringstream three;
  for (const char* odometry : {"0 0 3.0", "3 0 -3.0", "3 3 0.3"}) {
    three << "Odometry " << odometry << "\nLaser 3 1 1 1\n";
  }
  ASSERT_TRUE(ReadDukeLog(TempFile("lag.log", three.str()), &log).ok());
  ASSERT_EQ(log.records.size(), 3u);
  EXPECT_EQ(log.records[0].odometry, Eigen::Vector3d(0, 0, 3.0));
  EXPECT_NEAR(log.records[1].odometry(0), 2.0, 1e-12);
  EXPECT_NEAR(log.records[1].odometry(1), 0.0, 1e-12);
  EXPECT_NEAR(log.records[1].odometry(2), -3.0 - (2 * kPi - 6.0) / 3, 1e-12);
  EXPECT_NEAR(log.records[2].odometry(0), 3.0, 1e-12);
  EXPECT_NEAR(log.records[2].odometry(1), 2.0, 1e-12);
  EXPECT_NEAR(log.records[2].odometry(2), 0.3 + (-3.0 - 0.3 + 2 * kPi) / 3,
              1e-12);
  // Huge but finite odometry interpolates to a finite pose (a convex
  // combination, not at + lag * (before - at), which overflows here).
  ASSERT_TRUE(ReadDukeLog(TempFile("big.log",
                                   "Odometry 1e308 0 0\nLaser 2 1 1\n"
                                   "Odometry -1e308 0 0\nLaser 2 1 1\n"),
                          &log)
                  .ok());
  ASSERT_EQ(log.records.size(), 2u);
  EXPECT_TRUE(log.records[1].odometry.allFinite());
  EXPECT_NEAR(log.records[1].odometry(0) / 1e308, -1.0 / 3.0, 1e-12);
  Status s = ReadDukeLog(TempFile("h.log", "Laser 2 1 1\n"), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find("h.log:1: Laser line without a preceding Odometry"),
      std::string::npos);
  s = ReadDukeLog(TempFile("i.log", "Odometry 0 0 0\nLaser 3 1 1\n"), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("i.log:2: Laser line: expected 3 ranges, got 2"),
            std::string::npos)
      << s.message();
}

TEST(LaserLogReaderTest, ReadsMinesWheelTicks) {
  auto line = [](long t, int left, int right) {
    std::ostringstream os;
    os << t << " 0 " << left << " " << right;
    for (int i = 0; i < 20; ++i) os << " 0";
    for (int i = 0; i < 682; ++i) os << " " << (i % 2 == 0 ? 1500 : 0);
    os << " 0\n";
    return os.str();
  };
  // The scan of line k goes with the mean ticks of lines k - 1 and k - 2.
  // Both wheels 2000 ticks forward between lines 1 and 2: r * (pi + pi) =
  // 0.077 * 2 pi m straight, half of it at line 3 and all of it at line 4.
  const std::string text =
      line(1000000, 0, 0) + line(1100000, 0, 0) + line(1200000, 2000, 2000) +
      line(1300000, 2000, 2000) + line(1400000, 2000, 2100) +
      line(1500000, 2000, 2100);
  LaserLog log;
  ASSERT_TRUE(ReadLaserLog(TempFile("exp.dat", text), "auto", &log).ok());
  EXPECT_EQ(log.format, "mines");
  ASSERT_EQ(log.records.size(), 6u);
  EXPECT_EQ(log.records[2].odometry, Eigen::Vector3d::Zero());
  EXPECT_NEAR(log.records[3].odometry(0), 0.077 * kPi, 1e-12);
  EXPECT_NEAR(log.records[4].odometry(0), 0.077 * 2 * kPi, 1e-12);
  EXPECT_NEAR(log.records[4].odometry(2), 0.0, 1e-12);
  // Right wheel 100 ticks more at line 4, half of it in the mean of line 5:
  // dtheta = r * (50 pi / 2000) / h.
  EXPECT_NEAR(log.records[5].odometry(2), 0.077 * (50 * kPi / 2000) / 0.165,
              1e-12);
  const LaserScan& scan = log.records[0].scan;
  EXPECT_EQ(scan.size(), 682 - 140);  // 70 beams dropped at each edge
  EXPECT_NEAR(scan.bearings_rad[0], (-120.0 + 70 * 240.0 / 681.0) * kPi / 180,
              1e-12);
  EXPECT_EQ(scan.T_robot_sensor, Eigen::Vector3d(0.145, 0, 0));
  EXPECT_TRUE(scan.IsReturn(0));   // 1500 mm
  EXPECT_FALSE(scan.IsReturn(1));  // 0 = no return
  // De-skew: the sweep turns with the robot. Between records 0 and 1 nothing
  // moved, so beam 0 is where it was read. Between records 4 and 5 the robot
  // turned dtheta: the first kept beam was read 541/1024/2 of a line before
  // the scan's time, the last as long after, so in the scan's frame their
  // bearings move by -/+ that fraction of dtheta (the 6 mm the laser moves
  // shifts them by under 2.5 mrad more).
  const double nominal0 = (-120.0 + 70 * 240.0 / 681.0) * kPi / 180;
  EXPECT_NEAR(log.records[1].scan.bearings_rad[0], nominal0, 1e-12);
  EXPECT_NEAR(log.records[1].scan.ranges_m[0], 1.5, 1e-12);
  const double dtheta = 0.077 * (50 * kPi / 2000) / 0.165;
  const double half_span = 0.5 * 541.0 / 1024.0;
  const LaserScan& turned = log.records[5].scan;
  EXPECT_NEAR(turned.bearings_rad[0] - nominal0, -half_span * dtheta, 2.5e-3);
  const int last = turned.size() - 2;  // an even raw beam: a return
  ASSERT_TRUE(turned.IsReturn(last));
  EXPECT_NEAR(turned.bearings_rad[last] -
                  (-120.0 + (70 + last) * 240.0 / 681.0) * kPi / 180,
              half_span * dtheta * (last / 541.0 - 0.5) / 0.5, 2.5e-3);
  EXPECT_NEAR(turned.ranges_m[0], 1.5, 0.01);
  EXPECT_FALSE(turned.IsReturn(1));  // no-returns stay
  Status s = ReadMinesLog(TempFile("short.dat", "1 2 3 4\n"), &log);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("short.dat:1: expected 706 or 707 fields"),
            std::string::npos)
      << s.message();
}

// One line of the Mines format: timestamp, unused, wheel ticks, 20 unused,
// 682 ranges [mm] (`range` for every beam), trailing 0.
std::string MinesLine(long t, const std::string& left, const std::string& right,
                      const std::string& range = "1500") {
  std::ostringstream os;
  os << t << " 0 " << left << " " << right;
  for (int i = 0; i < 20; ++i) os << " 0";
  for (int i = 0; i < 682; ++i) os << " " << (i == 100 ? range : "1500");
  os << " 0\n";
  return os.str();
}

struct BadLog {
  const char* format;
  std::string text;
  const char* expected;  // substring of the error
};

// The inputs of the fuzz bugs 1, 3, 4, 5 and 6 (docs/reliability.md): each is
// a clear "source:line:" error now, and the output is left untouched.
TEST(LaserLogReaderTest, HostileInputsAreClearErrors) {
  const BadLog cases[] = {
      // 1: num_readings outside int's range (was undefined behaviour).
      {"carmen", "FLASER 1e308 1 2\n",
       "in:1: FLASER num_readings must be an integer in [2, 10000], got "
       "'1e308'"},
      {"duke", "Odometry 0 0 0\nLaser -1e10 1 2\n",
       "in:2: Laser num_readings must be an integer in [2, 10000], got "
       "'-1e10'"},
      {"duke", "Odometry 0 0 0\nLaser 2.5 1 2\n", "in:2: Laser num_readings"},
      // 3: wheel ticks whose dead-reckoned pose overflows (was NaN odometry).
      {"mines",
       MinesLine(1, "1e308", "0") + MinesLine(2, "1e308", "0") +
           MinesLine(3, "1e308", "0"),
       "in:3: wheel ticks out of range: left/right '1e308/0' and "
       "'1e308/0'"},
      // 4: negative ranges, as CARMEN already rejected them.
      {"duke", "Odometry 0 0 0\nLaser 2 1 -0.5\n",
       "in:2: negative range '-0.5'"},
      {"mines", MinesLine(1, "0", "0") + MinesLine(2, "0", "0", "-3"),
       "in:2: negative range '-3' (range 101, mm)"},
      // 5: a maximum range that leaves no valid reading.
      {"carmen", "PARAM robot_front_laser_max 0.3\n" + Carmen(181).substr(9),
       "in:1: PARAM robot_front_laser_max must be a range > 0.52 m"},
      {"carmen", "PARAM laser_front_laser_max -5\n",
       "in:1: PARAM laser_front_laser_max must be a range > 0.52 m"},
      // 6: errors about the whole input name its last line.
      {"carmen", "ODOM 0 0 0\n\nODOM 1 0 0\n", "in:3: no FLASER lines"},
      {"duke", "", "in:1: no Laser lines"},
      {"mines", "\n\n", "in:2: no scan lines"},
      {"auto", "\n# x\nhello\nFLASER 2 1 1\n",
       "in:3: cannot tell the log format"},
  };
  for (const BadLog& c : cases) {
    SCOPED_TRACE(c.text.substr(0, 60));
    LaserLog log;
    log.source = "untouched";
    const Status s = ParseLaserLog(c.text, "in", c.format, &log);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(c.expected), std::string::npos)
        << "got: " << s.message() << "\nexpected: " << c.expected;
    EXPECT_EQ(log.source, "untouched");
  }
  // A PARAM just above the limit leaves readings in [0.02, 0.03).
  LaserLog log;
  std::string text = Carmen(181);
  text.replace(text.find("laser_max 30.0"), 14, "laser_max 0.53");
  const Status s = ParseCarmenLog(text, "in", &log);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(log.records[0].scan.max_range_m, 0.03, 1e-12);
}

// The file readers are the parsers on the file's text.
TEST(LaserLogReaderTest, FileReadersAreTheParsersOnTheFileText) {
  const std::string text = Carmen(181);
  LaserLog from_file, parsed;
  const std::string path = TempFile("parse.log", text);
  ASSERT_TRUE(ReadLaserLog(path, "auto", &from_file).ok());
  ASSERT_TRUE(ParseLaserLog(text, path, "auto", &parsed).ok());
  EXPECT_EQ(parsed.source, path);
  EXPECT_EQ(parsed.format, "carmen");
  ASSERT_EQ(parsed.records.size(), from_file.records.size());
  EXPECT_EQ(parsed.records[0].scan.ranges_m,
            from_file.records[0].scan.ranges_m);
  std::string format;
  ASSERT_TRUE(DetectLaserLogFormat(text, "x", &format).ok());
  EXPECT_EQ(format, "carmen");
  const Status s = ParseLaserLog(text, "in", "vrml", &parsed);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("unknown laser log format 'vrml'"),
            std::string::npos);
}

TEST(LaserLogReaderTest, SharedDatasetsHaveTheDocumentedCounts) {
  const std::string dir = SPLAM_SHARED_DATASETS_DIR;
  if (!std::filesystem::exists(dir + "/dpslam_duke_loop5/loop5.log")) {
    GTEST_SKIP() << "shared datasets not found in " << dir;
  }
  LaserLog log;
  ASSERT_TRUE(
      ReadLaserLog(dir + "/radish_corrected_logs/intel-corrected.log.gz",
                   "auto", &log)
          .ok());
  EXPECT_EQ(log.records.size(), 910u);
  EXPECT_EQ(log.records[0].scan.size(), 180);
  ASSERT_TRUE(
      ReadLaserLog(dir + "/dpslam_duke_loop5/loop5.log", "auto", &log).ok());
  EXPECT_EQ(log.records.size(), 551u);
  ASSERT_TRUE(
      ReadLaserLog(dir + "/breezyslam_mines/exp1.dat", "auto", &log).ok());
  EXPECT_EQ(log.records.size(), 756u);
  EXPECT_NEAR(log.records.back().time_s - log.records.front().time_s, 74.6,
              0.1);
}

}  // namespace
}  // namespace splam
