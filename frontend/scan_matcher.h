// Scan matching: the relative pose between two laser scans by point-to-line
// ICP, with its covariance, and its information-weighted fusion with the
// odometry (the real-log path of `splam lines` uses it as the odometry
// factor).
//
// Frames: T_a_b = (x [m], y [m], theta [rad]) is robot frame b seen from robot
// frame a (factors/se2.h Between(T_w_a, T_w_b)); a point p_b of scan b is
// p_a = R(theta) p_b + t in frame a. Each scan's beams are first moved into
// its robot frame with LaserScan::T_robot_sensor. Covariances are those of
// (x, y, theta) of T_a_b, i.e. Lambda of factors/motion_model.h (pass them to
// RelativePoseFactorInformation).
//
// Algorithm (point-to-line ICP, Censi's PL-ICP cost with the line of the
// reference point's neighbourhood):
//   1. every return gets a local line: total least squares over up to
//      normal_half_window returns on each side within neighbourhood_radius_m
//      of it (consecutive points closer than max_neighbour_gap_m; a radius,
//      not a count, because 0.5 deg beams 1 m away are 9 mm apart, less than
//      the range noise); a neighbourhood with fewer than 3 points, an RMS
//      off the line above max_normal_rms_m or a thickness ratio
//      sqrt(lambda_min / lambda_max) above 0.3 (a corner, clutter) gives no
//      line and the point is not used. Normals point towards the sensor;
//   2. Gauss-Newton on r_i = n_j . (R p_i + t - c_j) over the points i of
//      scan b, j the nearest usable point of scan a (uniform grid), c_j, n_j
//      its neighbourhood's centroid and normal. A correspondence is used only
//      if it is within the gate, the normals agree within max_normal_angle_rad
//      (the two sides of a thin wall never match) and |r| is within
//      trim_sigmas robust sigmas (1.4826 MAD, at least sigma_range_m). The
//      gate starts at max_correspondence_m and shrinks by 0.7 per iteration to
//      min_correspondence_m; convergence needs the smallest gate and a step
//      dx with dx^T H dx < (convergence_sigmas sigma_range_m)^2 (a step of
//      10 % of a sigma of sigma_r^2 H^-1); after freeze_after_iterations
//      at the smallest gate the correspondences are kept fixed (nearest
//      neighbours that flip would make GN cycle);
//   3. covariance (Censi 2007, "An accurate closed-form estimate of ICP's
//      covariance", specialised to this cost): the estimate solves
//      J^T r(x, z) = 0, so to first order dx = -H^-1 J^T B dz with H = J^T J,
//      B = dr/dz over the ranges z of BOTH scans (the b point's own range and
//      every range of a's neighbourhood through its centroid and normal), and
//        Sigma = sigma^2 H^-1 (J^T B)(J^T B)^T H^-1,
//      sigma^2 = max(sigma_range_m^2, the range variance the residuals imply:
//      sum r_i^2 / sum |B_i|^2 * n / (n - 3)). The plain sigma^2 H^-1 is
//      not used: it ignores the noise of the reference scan and that one
//      reference neighbourhood serves several points (over 300 simulated
//      office pairs its ANEES is 4.1-4.8 where this one gives 2.7-2.8;
//      tests/frontend/scan_matcher_test.cc).
//      Added in quadrature: extra_sigma_translation_m, extra_sigma_rotation_rad
//      (model error of real walls; 0 in simulation);
//   4. outcomes other than kMatched mean "use the odometry" (checked in this
//      order): too few usable correspondences, fewer than
//      min_inlier_fraction of b's usable points matched (poor overlap, e.g. a
//      far-off guess), a degenerate geometry: the smallest eigenvalue of
//      H / n with theta scaled by the RMS point radius (H of unit normals, so
//      1 is the most a direction can get) below min_normalized_eigenvalue (a
//      corridor whose walls are all parallel; but see
//      degenerate_slide_sigma_m), or no convergence within max_iterations.
// Bad input (an empty scan, bearings and ranges of different lengths, a NaN
// bearing or range, a non-finite guess or sensor pose, invalid options) is a
// Status error. +Inf ranges are "no return" (factors/laser_scan.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/laser_scan.h"
#include "factors/motion_model.h"
#include "factors/status.h"

namespace splam {

struct ScanMatcherOptions {
  double sigma_range_m = 0.02;  ///< nominal range noise (a floor on sigma).
  int max_iterations = 40;
  double max_correspondence_m = 0.5;
  double min_correspondence_m = 0.1;
  double trim_sigmas = 3.0;
  int normal_half_window = 20;
  double neighbourhood_radius_m = 0.3;
  double max_neighbour_gap_m = 0.3;
  double max_normal_rms_m = 0.04;
  double max_normal_angle_rad = 0.5;
  int min_correspondences = 20;
  double min_inlier_fraction = 0.3;
  double min_normalized_eigenvalue = 0.02;
  double convergence_sigmas = 0.1;
  int freeze_after_iterations = 8;
  double extra_sigma_translation_m = 0.0;
  double extra_sigma_rotation_rad = 0.0;
  /// A corridor: > 0 keeps a converged match whose geometry is degenerate in
  /// one direction only, and that direction mostly a translation (its
  /// heading component below 0.5 in the scaled H of step 4), instead of
  /// failing it. The estimate is put back to the guess along that direction
  /// (ICP's value there rests on little), and the covariance gets this sigma
  /// more along it (per metre of its translation; ScanMatchResult::
  /// slide_direction), so a fusion keeps the guess along the corridor and the
  /// match across it and in heading. 0: every degenerate geometry is
  /// kDegenerate. Loop closures never slide (frontend/loop_closure.h).
  double degenerate_slide_sigma_m = 0.0;

  bool IsValid(std::string* error) const;
};

enum class ScanMatchOutcome {
  kMatched,
  kTooFewPoints,
  kPoorOverlap,
  kNotConverged,
  kDegenerate,
};
const char* ToString(ScanMatchOutcome outcome);

struct ScanMatchResult {
  ScanMatchOutcome outcome = ScanMatchOutcome::kTooFewPoints;
  /// The ICP estimate (the guess when nothing was matched).
  Eigen::Vector3d T_a_b = Eigen::Vector3d::Zero();
  /// Lambda of T_a_b (valid when outcome == kMatched).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  int iterations = 0;
  int correspondences = 0;  ///< used in the last iteration.
  int usable_points_b = 0;  ///< points of b with a local line.
  double inlier_fraction = 0.0;
  double rms_residual_m = 0.0;
  double sigma_m = 0.0;  ///< the sigma of step 3.
  double min_normalized_eigenvalue = 0.0;
  /// Set when a degenerate match was kept (degenerate_slide_sigma_m > 0):
  /// the unit translation direction left to the guess.
  bool slid = false;
  Eigen::Vector2d slide_direction = Eigen::Vector2d::Zero();
  /// sigma^2 H^-1 (the Gauss-Newton Hessian alone), for comparison only.
  Eigen::Matrix3d hessian_covariance = Eigen::Matrix3d::Identity();

  bool ok() const { return outcome == ScanMatchOutcome::kMatched; }
};

/// The residual of step 2, r = n_a . (R(theta) p_b + t - c_a), and (optional)
/// its Jacobian d r / d (x, y, theta) of T_a_b.
double PointToLineResidual(const Eigen::Vector2d& normal_a,
                           const Eigen::Vector2d& centroid_a,
                           const Eigen::Vector2d& p_b,
                           const Eigen::Vector3d& T_a_b,
                           Eigen::Vector3d* d_r_d_T_a_b);

/// The bad-input checks of MatchScans and CorrelativeMatch: for each scan an
/// empty scan, bearings and ranges of different lengths, a NaN bearing or
/// range, a non-finite sensor pose or range limit; a non-finite guess.
/// Errors start with `who` ("scan matching: scan a ...").
Status CheckMatchInputs(const LaserScan& scan_a, const LaserScan& scan_b,
                        const Eigen::Vector3d& T_a_b_guess,
                        const std::string& who);

/// Matches scan b against scan a from the guess T_a_b_guess (file comment).
Status MatchScans(const LaserScan& scan_a, const LaserScan& scan_b,
                  const Eigen::Vector3d& T_a_b_guess,
                  const ScanMatcherOptions& options, ScanMatchResult* result);

/// A submap as one virtual scan for MatchScans' scan a: the returns of
/// scans[first..last] moved into the robot frame of poses[center] with
/// Between(poses[center], poses[j]) (each scan's own T_robot_sensor applied),
/// scan `center` first, then the others nearest index first. Bearings and
/// ranges are about the robot origin (T_robot_sensor = 0, min_range_m 0,
/// max_range_m 1 m beyond the farthest return). Beams without a return stay
/// as +inf ranges and three more separate the scans, so each source scan is
/// one run of beams and MatchScans' local lines are still fitted within one
/// scan: a wall seen by several scans is several thin runs, not one blurred
/// band. A place seen again matches more of several views of it than of one
/// (clutter, occlusion, a narrow field of view). An approximation: MatchScans
/// orients every local line's normal towards the centre robot and takes the
/// beam directions from there, not from the source scan's own sensor. For a
/// window of nearby scans that differs only where a wall lies between the
/// centre and a source pose (a doorway), and there it costs correspondences
/// (the normals disagree) rather than adding wrong ones. Errors: first >
/// center, center > last, indices outside scans or poses, a non-finite pose, a
/// scan failing CheckMatchInputs' scan checks.
Status MakeSubmapScan(const std::vector<LaserScan>& scans,
                      const std::vector<Eigen::Vector3d>& poses, int center,
                      int first, int last, LaserScan* out);

/// Information-weighted fusion of two independent estimates of one T_a_b:
/// Sigma = (Sigma_1^-1 + Sigma_2^-1)^-1, T = T_1 + Sigma Sigma_2^-1 (T_2 - T_1)
/// with the heading difference wrapped. `mahalanobis2` (optional) receives
/// d^T (Sigma_1 + Sigma_2)^-1 d, d = T_2 - T_1 (chi-square, 3 dof, when both
/// are right). Errors: a non-SPD or non-finite covariance or pose.
Status FuseRelativePoses(const RelativePoseWithCovariance& first,
                         const RelativePoseWithCovariance& second,
                         RelativePoseWithCovariance* fused,
                         double* mahalanobis2);

/// Where the odometry factor of a scan came from.
enum class OdometrySource {
  kFused,           ///< scan match fused with the odometry.
  kMatchFailed,     ///< the match's outcome was not kMatched: odometry.
  kMatchDisagrees,  ///< match and odometry disagree beyond the gate: odometry.
};

/// The odometry factor for one scan pair: `odometry` fused with a successful
/// `match` (FuseRelativePoses) unless they disagree beyond the chi-square gate
/// (3 dof, gate_probability), in which case the odometry alone. Errors: as
/// FuseRelativePoses, gate_probability outside (0, 1).
Status ScanMatchedOdometry(const RelativePoseWithCovariance& odometry,
                           const ScanMatchResult& match,
                           double gate_probability,
                           RelativePoseWithCovariance* out,
                           OdometrySource* source);

}  // namespace splam
