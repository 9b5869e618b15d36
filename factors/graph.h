// Graph: the measurements of one dataset or simulation, in arrival order, as
// the readers (datasets/) produce them and the estimators (solvers/) consume
// them. Plain data; no Ceres.
//
// Frames and units: poses are T_world_robot = (x [m], y [m], theta [rad]);
// measurements are in the observing robot's frame. Pose ids and landmark ids
// are separate name spaces here; a reader whose format shares one id space
// (Victoria Park) checks that no id is used as both.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace splam {

using PoseId = int64_t;
using LandmarkId = int64_t;

enum class LandmarkKind { kPoint, kLine };

enum class EdgeKind {
  kRelativePose,  ///< pose -> pose, measurement T_a_b (3), information 3x3.
  kPosePrior,     ///< pose, measurement T_w_a (3), information 3x3.
  kPoint,         ///< pose -> point landmark, robot-frame (x, y), 2x2.
  kRangeBearing,  ///< pose -> point landmark, (range, bearing), 2x2.
  kBearing,       ///< pose -> point landmark, bearing (1), 1x1.
  kLine,          ///< pose -> line landmark, robot-frame (alpha, d), 2x2.
};

/// Dimension of the measurement of an edge kind (3, 2 or 1).
inline int MeasurementDim(EdgeKind kind) {
  switch (kind) {
    case EdgeKind::kRelativePose:
    case EdgeKind::kPosePrior:
      return 3;
    case EdgeKind::kBearing:
      return 1;
    default:
      return 2;
  }
}

inline bool IsLandmarkEdge(EdgeKind kind) {
  return kind != EdgeKind::kRelativePose && kind != EdgeKind::kPosePrior;
}

struct PoseVertex {
  PoseId id = 0;
  bool has_initial = false;
  Eigen::Vector3d initial = Eigen::Vector3d::Zero();
};

struct LandmarkVertex {
  LandmarkId id = 0;
  LandmarkKind kind = LandmarkKind::kPoint;
  bool has_initial = false;
  Eigen::Vector2d initial = Eigen::Vector2d::Zero();
};

struct Edge {
  EdgeKind kind = EdgeKind::kRelativePose;
  PoseId pose = 0;  ///< the observing pose (pose a of a relative pose).
  int64_t other =
      0;  ///< pose b (kRelativePose) or the landmark id; unused for priors.
  /// Only the first MeasurementDim(kind) entries / the top-left block are used.
  Eigen::Vector3d measurement = Eigen::Vector3d::Zero();
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  int source_line = 0;  ///< 1-based line in the input file, 0 if none.
};

struct Graph {
  std::string source;  ///< file name (for messages), or the simulator's name.
  std::vector<PoseVertex> poses;          ///< in order of first appearance.
  std::vector<LandmarkVertex> landmarks;  ///< in order of first appearance.
  std::vector<Edge> edges;                ///< in file / arrival order.
  std::vector<PoseId> fixed_poses;        ///< g2o FIX lines (gauge).
};

/// An estimate of every pose and landmark, by id.
struct Estimate {
  std::map<PoseId, Eigen::Vector3d> poses;
  std::map<LandmarkId, Eigen::Vector2d> landmarks;
};

}  // namespace splam
