// Reader for the UTIAS Multi-Robot Cooperative Localization and Mapping
// dataset (MRCLAM; K. Y. K. Leung, Y. Halpern, T. D. Barfoot, H. H. T. Liu,
// IJRR 30(8), 2011), one dataset folder (e.g. MRCLAM_Dataset6):
//   Barcodes.dat              subject barcode
//   Landmark_Groundtruth.dat  subject x y sigma_x sigma_y          [m]
//   RobotN_Odometry.dat       time v omega                  [s, m/s, rad/s]
//   RobotN_Measurement.dat    time barcode range bearing        [s, m, rad]
//   RobotN_Groundtruth.dat    time x y theta (Vicon)           [s, m, rad]
// for N = 1..5; '#' starts a comment. Measurement column 2 is a BARCODE,
// mapped to a subject with Barcodes.dat: subjects 1-5 are the robots, the
// others landmarks. Measurements of robots (not landmarks) and of unknown
// barcodes are dropped and counted.
//
// MrclamRobotRun turns one robot's log into a single-robot SLAM run for the
// estimators (graph + controls + Vicon reference):
//   - it starts at the first odometry time covered by ground truth, with the
//     first pose AT the Vicon pose (estimate and truth share a frame), and
//     ends at the last odometry time covered by ground truth;
//   - a graph pose at every distinct measurement time, and at least every
//     max_pose_interval_s in between;
//   - odometry sample i holds (v_i, omega_i) from t_i to t_{i+1}, split at
//     the pose times; each pose's odometry edge is IntegrateOdometry of those
//     controls with the given noise (eq. 5.40) and the raw controls are kept
//     for an EKF that predicts per control; a segment where the robot stood
//     still has a singular Lambda (no lateral motion, no Q) and gets Q dt
//     added, so that its edge has an information matrix;
//   - range-bearing edges to landmark subject ids (known association by
//     barcode) with information diag(1 / sigma_r^2, 1 / sigma_b^2);
//   - the reference of each pose is Vicon, linearly interpolated (heading
//     on the circle); NaN where the nearest Vicon samples are more than
//     max_groundtruth_gap_s apart.
//
// Errors name "file:line" and what was expected. On error nothing is written.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "factors/graph.h"
#include "factors/motion_model.h"
#include "factors/status.h"

namespace splam {

struct MrclamOdometry {
  double t = 0, v = 0, omega = 0;
};
struct MrclamMeasurement {
  double t = 0;
  int subject = 0;  ///< landmark subject (mapped from the barcode).
  double range = 0, bearing = 0;
};
struct MrclamPose {
  double t = 0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
};

struct MrclamRobotLog {
  int robot = 0;
  std::vector<MrclamOdometry> odometry;         ///< by time.
  std::vector<MrclamMeasurement> measurements;  ///< landmarks only, by time.
  std::vector<MrclamPose> groundtruth;          ///< by time.
  int dropped_robot_measurements = 0;
  int dropped_unknown_barcodes = 0;
};

struct MrclamDataset {
  std::string folder;
  std::map<int, Eigen::Vector2d> landmarks;  ///< subject -> Vicon (x, y).
  std::vector<MrclamRobotLog> robots;        ///< robots 1..5 in order.
};

/// Reads robots 1..5 (files that are missing are an error naming them).
Status ReadMrclam(const std::string& folder, MrclamDataset* dataset);

/// True if `folder` holds Barcodes.dat and Robot1_Odometry.dat.
bool LooksLikeMrclam(const std::string& folder);

/// Vicon pose at time t (linear interpolation, heading on the circle);
/// false outside the log or across a gap larger than max_gap_s.
bool InterpolateGroundtruth(const std::vector<MrclamPose>& groundtruth,
                            double t, double max_gap_s, Eigen::Vector3d* pose);

struct MrclamRunOptions {
  UnicycleNoise odometry_noise;
  double sigma_range_m = 0.1;
  double sigma_bearing_rad = 0.05;
  double max_pose_interval_s = 1.0;
  double max_groundtruth_gap_s = 0.25;
  /// Process only the first `max_seconds` of the log (0: all of it).
  double max_seconds = 0.0;
};

struct MrclamRun {
  Graph graph;
  std::vector<std::vector<UnicycleControl>> controls;  ///< per graph pose.
  std::vector<Eigen::Vector3d> reference;  ///< Vicon per pose (NaN if none).
  std::vector<double> pose_times;
};

Status MrclamRobotRun(const MrclamDataset& dataset, int robot_index,
                      const MrclamRunOptions& options, MrclamRun* run);

/// Noise parameters estimated once from the data against Vicon, for all
/// estimators alike:
///   odometry: over consecutive windows of `window_s`, the integrated
///   controls are compared with the Vicon relative pose; with white control
///   noise Var(e_forward) = sigma_v^2 sum dt^2 and Var(e_heading) =
///   sigma_omega^2 sum dt^2, so sigma^2 = mean(e^2 / sum dt^2) over windows;
///   measurements: sigma_range, sigma_bearing = RMS of (z - h(Vicon pose,
///   Vicon landmark)) over every landmark measurement, outliers included.
struct MrclamNoiseEstimate {
  double sigma_v_mps = 0, sigma_omega_radps = 0;
  double sigma_range_m = 0, sigma_bearing_rad = 0;
  /// Robust (1.4826 MAD) counterparts, for reporting.
  double mad_sigma_range_m = 0, mad_sigma_bearing_rad = 0;
  int odometry_windows = 0, measurements = 0;
};
Status EstimateMrclamNoise(const MrclamDataset& dataset, double window_s,
                           MrclamNoiseEstimate* estimate);

}  // namespace splam
