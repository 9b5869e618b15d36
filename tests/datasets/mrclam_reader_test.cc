// Tests of datasets/mrclam_reader: a small synthetic MRCLAM folder (barcode
// mapping, robot and unknown-barcode measurements dropped, bad input named
// by file:line), ground-truth interpolation, the single-robot run (pose
// times, controls split at pose times, odometry edges integrate them, first
// pose at Vicon), the noise estimate on exactly simulated data, and the real
// Dataset 6 counts when ../shared is present.
#include "datasets/mrclam_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "factors/angle.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"

namespace splam {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class MrclamFolder {
 public:
  explicit MrclamFolder(const std::string& name)
      : dir_(fs::temp_directory_path() /
             ("splam_mrclam_" + name + "_" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~MrclamFolder() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  std::string path() const { return dir_.string(); }

 private:
  fs::path dir_;
};

// Robot r drives straight along +x at 0.5 m/s from (0, r, 0) for 4 s;
// landmark 6 (barcode 63) at (2, 0).
void WriteStraightRun(MrclamFolder* f) {
  f->Write("Barcodes.dat", "# header\n1 5\n2 14\n3 41\n4 32\n5 23\n6 63\n");
  f->Write("Landmark_Groundtruth.dat", "# header\n6 2.0 0.0 0.001 0.001\n");
  for (int r = 1; r <= 5; ++r) {
    std::ostringstream odo, gt, meas;
    odo << "# Time v omega\n";
    gt << "# Time x y theta\n";
    meas << "# Time barcode range bearing\n";
    for (int i = 0; i <= 40; ++i) {
      const double t = 100.0 + 0.1 * i;
      odo << t << " 0.5 0.0\n";
      gt << t << " " << 0.05 * i << " " << r << " 0.0\n";
    }
    const Eigen::Vector2d h = ObserveRangeBearing<double>(
        Eigen::Vector3d(0.75, r, 0.0), Eigen::Vector2d(2.0, 0.0));
    meas << "101.5 63 " << h(0) << " " << h(1) << "\n";
    meas << "101.5 14 1.0 0.0\n";   // robot 2: not a landmark
    meas << "102.25 99 1.0 0.0\n";  // unknown barcode
    f->Write("Robot" + std::to_string(r) + "_Odometry.dat", odo.str());
    f->Write("Robot" + std::to_string(r) + "_Groundtruth.dat", gt.str());
    f->Write("Robot" + std::to_string(r) + "_Measurement.dat", meas.str());
  }
}

TEST(MrclamReader, ReadsAFolderAndMapsBarcodesToSubjects) {
  MrclamFolder f("good");
  WriteStraightRun(&f);
  EXPECT_TRUE(LooksLikeMrclam(f.path()));
  MrclamDataset d;
  const Status s = ReadMrclam(f.path(), &d);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(d.robots.size(), 5u);
  ASSERT_EQ(d.landmarks.size(), 1u);
  EXPECT_EQ(d.landmarks.at(6), Eigen::Vector2d(2.0, 0.0));
  const MrclamRobotLog& r1 = d.robots[0];
  EXPECT_EQ(r1.robot, 1);
  EXPECT_EQ(r1.odometry.size(), 41u);
  EXPECT_EQ(r1.groundtruth.size(), 41u);
  ASSERT_EQ(r1.measurements.size(), 1u);
  EXPECT_EQ(r1.measurements[0].subject, 6);
  EXPECT_EQ(r1.dropped_robot_measurements, 1);
  EXPECT_EQ(r1.dropped_unknown_barcodes, 1);
}

TEST(MrclamReader, BadInputNamesFileAndLine) {
  struct Case {
    std::string file, text, expected;
  };
  const std::vector<Case> cases = {
      {"Robot2_Odometry.dat", "# h\n100 0.5 0\n100.1 0.5\n",
       "Robot2_Odometry.dat:3"},
      {"Robot3_Groundtruth.dat", "100 0 0 nan\n", "not finite"},
      {"Robot1_Measurement.dat", "100 63 1.0 0.0 7\n", "trailing garbage"},
      {"Robot1_Measurement.dat", "100 63 -1.0 0.0\n", "range must be positive"},
      {"Robot4_Odometry.dat", "100 0.5 0\n99 0.5 0\n", "time goes backwards"},
      {"Barcodes.dat", "1 5\n2 5\n", "listed twice"},
      {"Landmark_Groundtruth.dat", "3 1 1 0 0\n", "integer > 5"},
      {"Robot1_Odometry.dat", "100 0.5 abc\n", "omega is not a number"},
  };
  for (const Case& c : cases) {
    MrclamFolder f("bad");
    WriteStraightRun(&f);
    f.Write(c.file, c.text);
    MrclamDataset d;
    d.folder = "untouched";
    const Status s = ReadMrclam(f.path(), &d);
    EXPECT_FALSE(s.ok()) << c.file;
    EXPECT_THAT(s.message(), HasSubstr(c.expected)) << s.message();
    EXPECT_EQ(d.folder, "untouched");
  }
  MrclamFolder missing("missing");
  WriteStraightRun(&missing);
  fs::remove(fs::path(missing.path()) / "Robot5_Groundtruth.dat");
  MrclamDataset d;
  const Status s = ReadMrclam(missing.path(), &d);
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("Robot5_Groundtruth.dat"));
}

TEST(MrclamReader, InterpolatesGroundTruthOnTheCircle) {
  std::vector<MrclamPose> gt = {{0.0, Eigen::Vector3d(0, 0, kPi - 0.1)},
                                {1.0, Eigen::Vector3d(1, 2, -kPi + 0.1)},
                                {5.0, Eigen::Vector3d(3, 3, 0)}};
  Eigen::Vector3d p;
  ASSERT_TRUE(InterpolateGroundtruth(gt, 0.5, 0.5 + 1.0, &p));
  EXPECT_NEAR(p(0), 0.5, 1e-12);
  EXPECT_NEAR(p(1), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(WrapAngle(p(2) - kPi)), 0.0, 1e-12);  // across the seam
  EXPECT_FALSE(InterpolateGroundtruth(gt, 3.0, 1.0, &p));    // 4 s gap
  EXPECT_FALSE(InterpolateGroundtruth(gt, -0.1, 1.0, &p));
  EXPECT_FALSE(InterpolateGroundtruth(gt, 5.1, 1.0, &p));
}

TEST(MrclamReader, RobotRunSplitsControlsAtPoseTimes) {
  MrclamFolder f("run");
  WriteStraightRun(&f);
  MrclamDataset d;
  ASSERT_TRUE(ReadMrclam(f.path(), &d).ok());
  MrclamRunOptions options;
  options.odometry_noise.sigma_v_mps = 0.05;
  options.odometry_noise.sigma_omega_radps = 0.05;
  options.max_pose_interval_s = 1.0;
  MrclamRun run;
  const Status s = MrclamRobotRun(d, 2, options, &run);
  ASSERT_TRUE(s.ok()) << s.message();
  // Poses: 100 (start), 101 (fill-in), 101.5 (measurement), 102.5, 103.5,
  // 104 (end; 0.5 s after the last fill-in is not a new pose).
  ASSERT_EQ(run.pose_times.size(), 5u);
  EXPECT_DOUBLE_EQ(run.pose_times[0], 100.0);
  EXPECT_NEAR(run.pose_times[1], 101.0, 1e-9);
  EXPECT_NEAR(run.pose_times[2], 101.5, 1e-9);
  EXPECT_NEAR(run.pose_times[3], 102.5, 1e-9);
  EXPECT_NEAR(run.pose_times[4], 103.5, 1e-9);
  ASSERT_TRUE(run.graph.poses[0].has_initial);
  EXPECT_NEAR((run.graph.poses[0].initial - Eigen::Vector3d(0, 3, 0)).norm(),
              0.0, 1e-12);
  // Controls of pose 2 cover 101 -> 101.5, summing to 0.5 s.
  double dt = 0;
  for (const UnicycleControl& u : run.controls[2]) dt += u.dt_s;
  EXPECT_NEAR(dt, 0.5, 1e-9);
  // Odometry edges integrate the controls: 0.5 m/s for 0.5 s.
  int odometry = 0, observations = 0;
  for (const Edge& e : run.graph.edges) {
    if (e.kind == EdgeKind::kRelativePose) {
      ++odometry;
      if (e.other == 2) {
        EXPECT_NEAR(e.measurement(0), 0.25, 1e-9);
      }
    } else {
      ++observations;
      EXPECT_EQ(e.kind, EdgeKind::kRangeBearing);
      EXPECT_EQ(e.pose, 2);
      EXPECT_EQ(e.other, 6);
    }
  }
  EXPECT_EQ(odometry, 4);
  EXPECT_EQ(observations, 1);
  for (size_t k = 0; k < run.reference.size(); ++k) {
    EXPECT_NEAR(run.reference[k](0), 0.5 * (run.pose_times[k] - 100.0), 1e-9);
  }
}

// Simulated log with known white control noise and measurement noise: the
// estimate recovers the sigmas within sampling error.
TEST(MrclamReader, NoiseEstimateRecoversSimulatedSigmas) {
  MrclamFolder f("noise");
  WriteStraightRun(&f);  // barcodes and landmark
  const double sigma_v = 0.05, sigma_w = 0.1, sigma_r = 0.03, sigma_b = 0.02;
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int r = 1; r <= 5; ++r) {
    std::ostringstream odo, gt, meas;
    odo.precision(12);
    gt.precision(12);
    meas.precision(12);
    Eigen::Vector3d x(0, 0, 0);
    const double dt = 0.02;
    for (int i = 0; i <= 10000; ++i) {
      const double t = 1000.0 + dt * i;
      const double v = 0.3, w = 0.2 * std::sin(0.01 * i);
      odo << t << " " << v + sigma_v * n01(rng) << " " << w + sigma_w * n01(rng)
          << "\n";
      gt << t << " " << x(0) << " " << x(1) << " " << x(2) << "\n";
      if (i % 10 == 0) {
        const Eigen::Vector2d h =
            ObserveRangeBearing<double>(x, Eigen::Vector2d(2.0, 0.0));
        meas << t << " 63 " << h(0) + sigma_r * n01(rng) << " "
             << WrapAngle(h(1) + sigma_b * n01(rng)) << "\n";
      }
      x = UnicycleStep<double>(x, v, w, dt);
    }
    f.Write("Robot" + std::to_string(r) + "_Odometry.dat", odo.str());
    f.Write("Robot" + std::to_string(r) + "_Groundtruth.dat", gt.str());
    f.Write("Robot" + std::to_string(r) + "_Measurement.dat", meas.str());
  }
  MrclamDataset d;
  ASSERT_TRUE(ReadMrclam(f.path(), &d).ok());
  MrclamNoiseEstimate e;
  ASSERT_TRUE(EstimateMrclamNoise(d, 1.0, &e).ok());
  // ~1000 windows and ~5000 residuals: relative sampling error of a sigma
  // is ~1/sqrt(2n) < 3 %; allow 10 % (odometry: first-order model).
  EXPECT_NEAR(e.sigma_v_mps, sigma_v, 0.1 * sigma_v);
  EXPECT_NEAR(e.sigma_omega_radps, sigma_w, 0.1 * sigma_w);
  EXPECT_NEAR(e.sigma_range_m, sigma_r, 0.1 * sigma_r);
  EXPECT_NEAR(e.sigma_bearing_rad, sigma_b, 0.1 * sigma_b);
}

TEST(MrclamReader, RealDataset6Counts) {
  const std::string folder =
      std::string(SPLAM_SHARED_DATASETS_DIR) + "/mrclam_dataset6";
  if (!LooksLikeMrclam(folder)) {
    GTEST_SKIP() << "MRCLAM Dataset 6 not found at " << folder;
  }
  MrclamDataset d;
  const Status s = ReadMrclam(folder, &d);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(d.landmarks.size(), 15u);
  // The counts of ../shared/datasets/README.md (robot 1).
  const MrclamRobotLog& r1 = d.robots[0];
  EXPECT_EQ(r1.groundtruth.size(), 49241u);
  EXPECT_EQ(r1.odometry.size(), 61785u);
  EXPECT_EQ(r1.measurements.size(), 1534u);
  EXPECT_EQ(r1.dropped_robot_measurements, 407);
  EXPECT_EQ(r1.dropped_unknown_barcodes, 1);
}

}  // namespace
}  // namespace splam
