// Line extraction from one laser scan (thesis 5.3): lines (alpha, d) in the
// robot frame with their 2x2 covariance from the range noise (eq. 5.12-5.18)
// and the segment end points (eq. 5.2).
//
// Algorithm: split-and-merge (iterative end-point fit). In the comparison of
// Nguyen et al. ("A comparison of line extraction algorithms using 2D laser
// rangefinder for indoor mobile robotics", IROS 2005) split-and-merge and the
// incremental method were the fastest and among the most correct, while
// RANSAC and the Hough transform were slower and less precise; split-and-merge
// needs no random draws (deterministic, testable) and works on the ordered
// beams a laser gives. Steps:
//   1. runs: consecutive returns whose points are closer than
//      max(max_point_gap_m, gap_range_factor * r * bearing step) (a range jump
//      or a missing return ends a run);
//   2. split: a run splits at the point farthest from the chord between its
//      end points while that distance exceeds split_distance_m;
//   3. fit: total least squares on the points gives (alpha, d); Gauss-Newton
//      on the range model r_l = d / cos(alpha - theta_l) (eq. 5.14-5.15), the
//      maximum-likelihood fit when only the ranges are noisy, refines it; the
//      covariance is Sigma = (J^T R^-1 J)^-1 with R = sigma_r^2 I at the
//      estimate (eq. 5.16-5.18); beams at more than max_incidence_rad from
//      the line's normal are left out of the fit; a fit whose information
//      matrix has a reciprocal condition number below 1e-12 (points that
//      share a bearing: coincident points, a zero-length line) or whose
//      covariance fails a Cholesky factorisation is rejected;
//   4. merge: neighbouring segments whose lines agree within the chi-square
//      gate merge_chi2_probability (Mahalanobis distance of the difference
//      with Sigma_1 + Sigma_2) are refitted as one;
//   4c. end points farther than 3 sigma_r from their line are trimmed;
//   5. keep lines with >= min_points points, end points >= min_length_m apart,
//      range residuals with RMS <= max_rms_sigma * sigma_r (a curved or
//      cluttered run is not a line), both end beams within 3 sigma_r of the
//      line (a line whose step 4c trim could not get there is dropped) and
//      a positive definite robot-frame covariance.
// End points are the first and last points of the segment projected
// orthogonally onto the fitted line (eq. 5.2 gives the raw points; projecting
// keeps them on the feature as eq. 5.4 does).
//
// Frames: the fit is done in the sensor frame and transformed into the robot
// frame with LineToWorld(T_robot_sensor, .) (factors/line_factor.h) and its
// Jacobian, so the covariance stays consistent with a sensor offset.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/laser_scan.h"
#include "factors/status.h"

namespace splam {

struct LineExtractionOptions {
  double sigma_range_m = 0.02;  ///< range noise sigma_r (eq. 5.12).
  int min_points = 8;
  double min_length_m = 0.5;  ///< the real robot needed >= 1 m lines.
  double split_distance_m = 0.1;
  double max_point_gap_m = 0.3;
  double gap_range_factor = 4.0;
  double merge_chi2_probability = 0.999;
  double max_rms_sigma = 3.0;
  int gauss_newton_iterations = 3;
  /// Beams hitting the line at more than this angle from its normal are
  /// left out of the fit (grazing incidence: the range model is strongly
  /// non-linear there and eq. 5.18 underestimates the spread).
  double max_incidence_rad = 1.2;

  bool IsValid(std::string* error) const;
};

struct LineObservation {
  Eigen::Vector2d line =
      Eigen::Vector2d::Zero();  ///< (alpha [rad], d [m]) robot frame.
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();
  Eigen::Vector2d endpoint_a = Eigen::Vector2d::Zero();  ///< robot frame [m].
  Eigen::Vector2d endpoint_b = Eigen::Vector2d::Zero();
  int first_beam = 0;  ///< beam index range [first_beam, last_beam].
  int last_beam = 0;
  int num_points = 0;
  double rms_residual_m = 0.0;

  double length() const { return (endpoint_b - endpoint_a).norm(); }
};

/// Fits one line to beams [first, last] of the scan that are returns (sensor
/// frame, steps 3 of the file comment). False if fewer than 2 returns or the
/// fit degenerates (fewer than 2 beams used, an ill-conditioned information
/// matrix, a covariance that is not positive definite).
bool FitLine(const LaserScan& scan, int first, int last,
             const LineExtractionOptions& options, LineObservation* line);

/// Extracts the lines of one scan (robot frame). Errors: invalid options,
/// a scan whose bearings and ranges differ in length.
Status ExtractLines(const LaserScan& scan, const LineExtractionOptions& options,
                    std::vector<LineObservation>* lines);

/// Covariance of (alpha, d) from the deviation of a real wall from its line:
/// the wall is modelled as offset from the fitted line, perpendicularly, by
/// independent N(0, sigma_wall_m^2) at the segment's two end points a and b
/// (any frame, the line's). With t_a, t_b the end points' coordinates along
/// the line's direction (-sin alpha, cos alpha) and L = t_b - t_a, the line
/// through the offset end points moves by J (e_a, e_b) with
///   J = [1/L, -1/L; t_b/L, -t_a/L],
/// so Var alpha = 2 s^2 / L^2, Var d = s^2 (t_a^2 + t_b^2) / L^2 and
/// Cov = s^2 (t_a + t_b) / L^2: a short segment far along its line has a
/// large, correlated d error, which a diagonal floor does not describe.
/// |L| is floored at 1 mm (a degenerate segment).
Eigen::Matrix2d WallDeviationCovariance(const Eigen::Vector2d& line,
                                        const Eigen::Vector2d& endpoint_a,
                                        const Eigen::Vector2d& endpoint_b,
                                        double sigma_wall_m);

/// Moves a sensor-frame observation into the robot frame (line, covariance
/// through the Jacobian of LineToWorld, end points).
LineObservation SensorToRobot(const LineObservation& in_sensor,
                              const Eigen::Vector3d& T_robot_sensor);

}  // namespace splam
