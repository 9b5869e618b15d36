// LineSlam: laser line-feature SLAM on the Smoother (thesis 5.3, 5.5).
//
// Per scan k (pose id k):
//   1. pose k is composed from pose k-1 and the odometry T_{k-1,k} (a
//      RelativePoseFactor with the given information); pose 0 is the gauge;
//   2. lines are extracted from the scan (frontend/line_extraction.h);
//   3. association (thesis 5.30): each line is compared with the predicted
//      observation h(x_k, lambda_j) (factors/line_factor.h ObserveLine, the
//      one model) of every mapped line that passes a cheap pre-filter; the
//      innovation covariance is S = J P J^T + Sigma_z, with P the smoother's
//      joint marginal of pose k and the candidates and J = dh/d(x, lambda)
//      from the LineFactor's autodiff. The nearest (Mahalanobis) candidate
//      inside the chi-square gate (2 dof, gate_probability) wins; if two lines
//      of one scan pick the same feature (a wall broken by a doorway), the
//      nearer one becomes the factor and both segments go to the segment map.
//      Innovations wrap alpha, and the prediction is formed in the robot frame
//      where d > 0, so a wall whose alpha is near +-pi is never duplicated.
//      A candidate must also be near in extent: the observed segment, placed
//      in the world with the pose estimate, must come within segment_gate_m
//      (+ 3 position sigmas) of the feature's mapped segments along its line.
//      A line with two or more features inside the gate is ambiguous and is
//      not used at all;
//   4. false lines: an unassociated line starts a TENTATIVE feature that lives
//      outside the smoother. It is confirmed, and enters the smoother with all
//      its buffered observations, once seen in `confirm_scans` scans; a
//      tentative feature not seen for `tentative_max_age_scans` scans is
//      deleted. A spurious line from one noisy scan therefore never pulls a
//      pose. A line that reaches confirmation but matches an existing feature
//      (gate and extent, from its newest observation) joins that feature;
//   5. Update() (incremental), then the segment map Omega is re-projected
//      onto the new line estimates (eq. 5.4) and the scan's segments added.
// Finish() solves in full and re-derives Omega from every observed segment
// at the final estimate (final_segment_max_offset_m).
// With `known` labels (simulation) step 3-4 are replaced by the labels.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "factors/laser_scan.h"
#include "factors/status.h"
#include "frontend/line_extraction.h"
#include "frontend/segment_map.h"
#include "solvers/smoother.h"

namespace splam {

struct LineSlamOptions {
  LineExtractionOptions extraction;
  SmootherOptions smoother;
  double gate_probability = 0.9999;  ///< chi-square, 2 dof (eq. 5.30).
  int confirm_scans = 2;
  int tentative_max_age_scans = 5;
  /// Pre-filter before the Mahalanobis test (keeps the covariance query small).
  double prefilter_alpha_rad = 0.6;
  double prefilter_d_m = 1.5;
  /// Added in quadrature to every extracted line covariance (model error of
  /// real walls; 0 in simulation, where eq. 5.18 is exact).
  double extra_sigma_alpha_rad = 0.0;
  double extra_sigma_d_m = 0.0;
  /// Also added to every extracted line covariance: a real wall deviates
  /// from a straight line by about this much [m] perpendicularly, modelled as
  /// independent offsets at the two segment ends (WallDeviationCovariance,
  /// frontend/line_extraction.h). 0 in simulation, where the walls are
  /// straight.
  double wall_sigma_m = 0.0;
  /// Tentative matching uses Sigma_new + Sigma_first + this (drift between
  /// the scans of a tentative feature).
  double tentative_sigma_alpha_rad = 0.03;
  double tentative_sigma_d_m = 0.1;
  double segment_merge_gap_m = 0.1;
  /// Association also needs the observed segment (in the world, from the
  /// pose estimate) within this distance plus 3 position sigmas of the
  /// feature's mapped segments, measured along the line.
  double segment_gate_m = 1.0;
  /// Finish() re-derives the segment map from every observed segment at the
  /// final poses and lines (eq. 5.3 with the smoothed estimate), keeping a
  /// segment only where both its end points lie within this distance [m] of
  /// the feature's final line: a piece of a curved wall, or one placed by a
  /// pose that a later loop closure moved, no longer stretches the feature
  /// across a corridor. Infinity keeps every piece, placed at the final
  /// poses. A feature whose pieces are all dropped stays a feature (counted
  /// in features()) but has no segment.
  double final_segment_max_offset_m = 0.15;

  bool IsValid(std::string* error) const;
};

/// Adds the options' model error of real walls (extra_sigma_*, wall_sigma_m)
/// to each extracted line's covariance, as LineSlam does before association.
void AddWallModelError(const LineSlamOptions& options,
                       std::vector<LineObservation>* lines);

struct LineSlamStats {
  int scans = 0;
  int lines_extracted = 0;
  int associated = 0;
  int duplicates_in_scan = 0;
  int tentative_created = 0;
  int confirmed = 0;
  int tentative_deleted = 0;
  int covariance_failures = 0;
  int ambiguous = 0;        ///< lines with two features in the gate (unused).
  int joined_existing = 0;  ///< confirmed lines that joined a feature.
};

class LineSlam {
 public:
  /// Returns the truth label of a line of scan k (or -1 for none); used for
  /// known association and, in every mode, for evaluation votes.
  using Labeler = std::function<int64_t(int scan, const LineObservation& line)>;

  explicit LineSlam(LineSlamOptions options = LineSlamOptions());

  /// First scan: the robot at T_w_0.
  Status Start(const Eigen::Vector3d& T_w_0, const LaserScan& scan,
               const Labeler* labels = nullptr, bool known_association = false);
  /// Next scan after odometry T_prev_this with its information (3x3, SPD).
  Status AddScan(const Eigen::Vector3d& T_prev_this,
                 const Eigen::Matrix3d& odometry_information,
                 const LaserScan& scan, const Labeler* labels = nullptr,
                 bool known_association = false);
  /// Full solve, then the segment map is re-derived at the final estimate
  /// (final_segment_max_offset_m); segments_dropped() counts the pieces left
  /// out. Terminal: AddScan after Finish is an error (the re-derived map is
  /// not the one association gates against).
  SolveSummary Finish();
  int segments_dropped() const { return segments_dropped_; }

  const Smoother& smoother() const { return *smoother_; }
  Smoother& smoother() { return *smoother_; }
  const SegmentMap& segments() const { return segments_; }
  const LineSlamStats& stats() const { return stats_; }
  /// Confirmed features (smoother landmarks), in order of creation.
  const std::vector<LandmarkId>& features() const { return features_; }
  /// Truth-label votes per confirmed feature (label -> observations).
  const std::map<LandmarkId, std::map<int64_t, int>>& votes() const {
    return votes_;
  }
  /// The lines extracted from the last scan (robot frame).
  const std::vector<LineObservation>& last_lines() const { return last_lines_; }
  int num_scans() const { return stats_.scans; }

 private:
  struct Buffered {
    PoseId pose;
    LineObservation obs;
    int64_t label;
  };
  /// An observed segment of a feature: its end points in pose `pose`'s frame.
  struct ObservedSegment {
    PoseId pose;
    LandmarkId id;
    Eigen::Vector2d a, b;
  };
  struct Tentative {
    Eigen::Vector2d line_w;
    Eigen::Matrix2d first_covariance;
    std::vector<Buffered> observations;
    int scans_seen = 0;
    int last_scan = 0;
  };
  Status ProcessScan(PoseId pose, const LaserScan& scan, const Labeler* labels,
                     bool known);
  Status AddObservation(PoseId pose, LandmarkId id, const LineObservation& obs,
                        int64_t label, bool add_factor);
  Status Confirm(Tentative* t);
  void AddSegment(PoseId pose, LandmarkId id, const LineObservation& obs);
  void ReprojectAll();
  LandmarkId MatchingFeature(const Tentative& t) const;

  LineSlamOptions options_;
  std::unique_ptr<Smoother> smoother_;
  SegmentMap segments_;
  std::vector<ObservedSegment> observed_segments_;
  int segments_dropped_ = 0;
  bool finished_ = false;
  LineSlamStats stats_;
  std::vector<LandmarkId> features_;
  std::map<LandmarkId, std::map<int64_t, int>> votes_;
  std::map<int64_t, LandmarkId> known_ids_;
  std::map<LandmarkId, std::set<PoseId>> observed_by_;
  std::vector<Tentative> tentatives_;
  std::vector<LineObservation> last_lines_;
  LandmarkId next_id_ = 0;
  PoseId last_pose_ = -1;
};

}  // namespace splam
