// The three-mode state machine of the attractor strategy (thesis 4.5.3,
// Fig 4-5) and the exploration grid it draws exploration points from.
//
// Modes: explore / improve localisation / improve map. Stage (i) (while
// exploration points remain): all three modes; stage (ii) (every point seen):
// only the two "improve" modes. Decisions use the largest eigenvalue of the
// robot's position covariance and of every feature's covariance [m^2]:
//   robot > localise_robot                      -> improve localisation, the
//       nearest well-defined feature (< well_defined) as reference, else the
//       best-defined one;
//   else some feature > map_feature              -> improve map, the nearest
//       poorly-defined feature (> poorly_defined), else the worst-defined;
//   else stage (i)                               -> explore, the nearest
//       remaining exploration point;
//   else (stage ii)                              -> improve map as above,
//       or, with stage_two_tour (default), a tour: the worst-defined feature
//       not yet visited in this round (a round ends when every feature has
//       been visited). Without the tour the worst-defined feature is chosen
//       again and again, and a feature that one more look cannot improve
//       (seen from one side only, at the box edge) holds the robot for the
//       rest of the run.
// The machine keeps its mode and reference until (a) the reference falls in
// the sensor's footprint (an exploration point: once it is removed), or (b)
// the robot's uncertainty exceeds localise_robot while not already improving
// localisation (4.5.3.2). Every mode change is logged with its reason.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "factors/status.h"
#include "planning/point_active_slam.h"

namespace splam {

enum class ActiveMode { kNone, kExplore, kImproveLocalisation, kImproveMap };
const char* ActiveModeName(ActiveMode mode);

struct ModeThresholds {
  double well_defined = 0.02;   ///< feature max eigenvalue [m^2]
  double poorly_defined = 0.2;  ///< feature max eigenvalue [m^2]
  double localise_robot = 0.1;  ///< robot position max eigenvalue [m^2]
  double map_feature = 0.2;     ///< feature max eigenvalue [m^2]
  /// Hysteresis of improve localisation: once in it, a decision keeps it
  /// until the robot is below localise_release * localise_robot (1: the
  /// thesis, which leaves as soon as the robot is below the threshold).
  double localise_release = 1.0;
  /// Stage (ii) visits the features in turn, worst first (see above); false:
  /// the worst-defined feature every time.
  bool stage_two_tour = true;
  bool IsValid(std::string* error) const;
};

/// Exploration points on a square grid over [-h, h]^2 (cell centres, spacing
/// `spacing_m`), removed once within sensor range (or, optionally, once in
/// the sensor footprint: range and field of view).
class ExplorationGrid {
 public:
  ExplorationGrid() = default;
  ExplorationGrid(double half_size_m, double spacing_m);
  /// Removes the points `sensor` sees from `pose`; returns how many.
  int RemoveSeen(const Eigen::Vector3d& pose, const PointSensor& sensor);
  /// Removes the points within `range_m` of `xy` (4.5.3.3: "removed once
  /// they fall within the range of the sensor"); returns how many.
  int RemoveInRange(const Eigen::Vector2d& xy, double range_m);
  const std::vector<Eigen::Vector2d>& remaining() const { return remaining_; }
  int total() const { return total_; }
  double CoveragePct() const;
  /// Index into remaining() of the nearest point to `p`, -1 if none.
  int Nearest(const Eigen::Vector2d& p) const;

 private:
  std::vector<Eigen::Vector2d> remaining_;
  int total_ = 0;
};

/// What the machine reads from the belief.
struct ModeInput {
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  double robot_max_eigenvalue = 0.0;  ///< of the 2x2 position block
  std::vector<Eigen::Vector2d> features;
  std::vector<double> feature_max_eigenvalue;
};

/// ModeInput from a SlamPrediction (mean, covariance).
ModeInput ModeInputFromState(const SlamPrediction& state);

struct ModeDecision {
  ActiveMode mode = ActiveMode::kNone;
  Eigen::Vector2d reference = Eigen::Vector2d::Zero();
  int feature = -1;  ///< selected feature (improve modes), -1 for a point
  std::string reason;
};

struct ModeTransition {
  int step = 0;
  ActiveMode from = ActiveMode::kNone;
  ActiveMode to = ActiveMode::kNone;
  std::string reason;
};

class ModeMachine {
 public:
  ModeMachine(ModeThresholds thresholds, PointSensor sensor)
      : thresholds_(thresholds), sensor_(sensor) {}

  /// One decision at `step`; `grid` must already have the points seen from
  /// the current pose removed.
  const ModeDecision& Step(int step, const ModeInput& input,
                           const ExplorationGrid& grid);
  const ModeDecision& current() const { return current_; }
  const std::vector<ModeTransition>& transitions() const { return log_; }

 private:
  ModeDecision Decide(const ModeInput& input,
                      const ExplorationGrid& grid) const;
  /// Marks the stage-(ii) reference just reached as visited.
  void MarkToured(int feature, int num_features);
  bool ReferenceReached(const ModeInput& input,
                        const ExplorationGrid& grid) const;

  ModeThresholds thresholds_;
  PointSensor sensor_;
  ModeDecision current_;
  std::vector<ModeTransition> log_;
  std::vector<bool> toured_;  ///< stage (ii): visited in this round
};

}  // namespace splam
