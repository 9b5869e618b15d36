#include "solvers/smoother_association.h"

#include <cmath>
#include <string>

#include "factors/noise.h"
#include "factors/range_bearing_factor.h"
#include "factors/se2.h"
#include "solvers/ekf.h"

namespace splam {
namespace {

bool IsFeatureEdge(EdgeKind kind) {
  return kind == EdgeKind::kPoint || kind == EdgeKind::kRangeBearing ||
         kind == EdgeKind::kLine;
}

LandmarkKind LandmarkKindOf(EdgeKind kind) {
  return kind == EdgeKind::kLine ? LandmarkKind::kLine : LandmarkKind::kPoint;
}

std::string EdgeText(size_t i, const Edge& e) {
  std::string text = "association: edge " + std::to_string(i);
  if (e.source_line > 0)
    text += " (line " + std::to_string(e.source_line) + ")";
  return text;
}

// World position of a point observation made from pose T.
Eigen::Vector2d PointInWorld(EdgeKind kind, const Eigen::Vector3d& T,
                             const Eigen::Vector2d& z) {
  if (kind == EdgeKind::kRangeBearing) {
    return RangeBearingToWorld<double>(T, z(0), z(1));
  }
  return TransformPoint<double>(T, z);
}

}  // namespace

bool SmootherAssociationOptions::IsValid(std::string* error) const {
  if (!(candidate_radius_m > 0)) {  // NaN fails too; infinity is allowed
    *error = "candidate_radius_m must be > 0";
    return false;
  }
  return association.IsValid(error);
}

SmootherAssociator::SmootherAssociator(SmootherAssociationOptions options,
                                       LandmarkId first_new_id)
    : options_(options), next_id_(first_new_id) {}

Status SmootherAssociator::Associate(PoseId pose, Smoother* smoother,
                                     std::vector<Edge>* edges) {
  std::string error;
  if (!options_.IsValid(&error)) {
    return Status::Error("SmootherAssociationOptions: " + error);
  }
  if (!smoother->HasPose(pose) || smoother->IsMarginalised(pose)) {
    return Status::Error("association: pose " + std::to_string(pose) +
                         " is not in the problem");
  }
  // Validate everything before anything changes.
  std::vector<Eigen::Matrix2d> R(edges->size());
  for (size_t i = 0; i < edges->size(); ++i) {
    const Edge& e = (*edges)[i];
    if (!IsFeatureEdge(e.kind)) {
      return Status::Error(EdgeText(i, e) +
                           ": not a point, range-bearing or line observation");
    }
    if (e.pose != pose) {
      return Status::Error(EdgeText(i, e) + ": observed from pose " +
                           std::to_string(e.pose) + ", expected " +
                           std::to_string(pose));
    }
    if (!e.measurement.head<2>().allFinite()) {
      return Status::Error(EdgeText(i, e) + ": measurement is not finite");
    }
    const Eigen::Matrix2d information = e.information.topLeftCorner<2, 2>();
    Status s = ValidateSpd<2>(information, "information");
    if (!s.ok()) return Status::Error(EdgeText(i, e) + ": " + s.message());
    R[i] = information.inverse();
    R[i] = 0.5 * (R[i] + R[i].transpose());
  }
  if (edges->empty()) return Status::Ok();

  const Eigen::Vector3d T = smoother->Pose(pose);
  std::vector<std::vector<AssociationCandidate>> candidates(edges->size());
  // A candidate's feature_id indexes this list (ids are 64-bit).
  std::vector<LandmarkId> candidate_ids;
  for (LandmarkKind kind : {LandmarkKind::kPoint, LandmarkKind::kLine}) {
    std::vector<size_t> observations;
    for (size_t i = 0; i < edges->size(); ++i) {
      if (LandmarkKindOf((*edges)[i].kind) == kind) observations.push_back(i);
    }
    if (observations.empty()) continue;
    // Candidates: the kind's landmarks, near one of the observations.
    std::vector<LandmarkId> ids;
    for (LandmarkId id : smoother->ActiveLandmarks(kind)) {
      bool near = kind == LandmarkKind::kLine ||
                  std::isinf(options_.candidate_radius_m);
      const Eigen::Vector2d l = smoother->Landmark(id);
      for (size_t k = 0; k < observations.size() && !near; ++k) {
        const Edge& e = (*edges)[observations[k]];
        near = (PointInWorld(e.kind, T, e.measurement.head<2>()) - l).norm() <=
               options_.candidate_radius_m;
      }
      if (near) ids.push_back(id);
    }
    if (ids.empty()) continue;
    Eigen::MatrixXd P;
    Status s = smoother->MarginalCovariance({pose}, ids, &P);
    if (!s.ok()) {
      return Status::Error(
          "association: covariance of pose " + std::to_string(pose) + " and " +
          std::to_string(ids.size()) + " landmarks: " + s.message());
    }
    for (size_t c = 0; c < ids.size(); ++c) {
      const int index = static_cast<int>(candidate_ids.size());
      candidate_ids.push_back(ids[c]);
      const Eigen::Vector2d l = smoother->Landmark(ids[c]);
      const int o = 3 + 2 * static_cast<int>(c);
      Eigen::Matrix<double, 5, 5> Pj;
      Pj.topLeftCorner<3, 3>() = P.topLeftCorner<3, 3>();
      Pj.topRightCorner<3, 2>() = P.block<3, 2>(0, o);
      Pj.bottomLeftCorner<2, 3>() = P.block<2, 3>(o, 0);
      Pj.bottomRightCorner<2, 2>() = P.block<2, 2>(o, o);
      for (size_t i : observations) {
        const Edge& e = (*edges)[i];
        Eigen::Matrix<double, 2, 3> Hp;
        Eigen::Matrix2d Hl;
        const Eigen::Vector2d z_hat =
            LineariseFeatureObservation(e.kind, T, l, &Hp, &Hl);
        Eigen::Matrix<double, 2, 5> J;
        J << Hp, Hl;
        AssociationCandidate a;
        a.feature_id = index;
        a.innovation =
            MeasurementInnovation(e.kind, e.measurement.head<2>(), z_hat);
        Eigen::Matrix2d S = J * Pj * J.transpose() + R[i];
        a.innovation_covariance = 0.5 * (S + S.transpose());
        if (!a.innovation.allFinite() || !a.innovation_covariance.allFinite()) {
          continue;  // a landmark at the sensor has no bearing
        }
        candidates[i].push_back(std::move(a));
      }
    }
  }
  std::vector<Association> assoc;
  Status s = AssociateNearestNeighbourExclusive(candidates,
                                                options_.association, &assoc);
  if (!s.ok()) return Status::Error("association: " + s.message());

  std::vector<Edge> kept;
  SmootherAssociationStats stats = stats_;
  stats.observations += static_cast<int>(edges->size());
  for (size_t i = 0; i < edges->size(); ++i) {
    Edge e = (*edges)[i];
    if (assoc[i].ambiguous) {
      ++stats.dropped;
      continue;
    }
    if (assoc[i].is_new) {
      while (smoother->HasLandmark(next_id_)) ++next_id_;
      e.other = next_id_++;
      ++stats.created;
    } else {
      e.other = candidate_ids[assoc[i].feature_id];
      ++stats.associated;
    }
    kept.push_back(e);
  }
  *edges = std::move(kept);
  stats_ = stats;
  return Status::Ok();
}

}  // namespace splam
