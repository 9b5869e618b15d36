#include "solvers/line_slam.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "factors/line_factor.h"
#include "factors/se2.h"
#include "frontend/data_association.h"

namespace splam {
namespace {

// The gate and d^2 of a line innovation are frontend/data_association's, the
// ones the EKF and the smoothers' nearest neighbour use. A candidate whose S
// is not positive definite gets d^2 = +inf (never inside a gate).
double LineGate(double gate_probability) {
  AssociationOptions options;
  options.gate_probability = gate_probability;
  return AssociationGate(options, 2);
}

double LineMahalanobis(const Eigen::Vector2d& r, const Eigen::Matrix2d& S) {
  double d2 = 0.0;
  const Eigen::Matrix2d symmetric = 0.5 * (S + S.transpose());
  if (!SquaredMahalanobis(r, symmetric, &d2).ok()) {
    return std::numeric_limits<double>::infinity();
  }
  return d2;
}

bool Finite(double v) { return std::isfinite(v); }

// Predicted observation h(x, lambda) - z (alpha wrapped) and its Jacobians,
// from the LineFactor itself (one model): with identity square-root
// information its residual is exactly the innovation.
bool Innovation(const Eigen::Vector3d& pose, const Eigen::Vector2d& line_w,
                const Eigen::Vector2d& z, Eigen::Vector2d* r,
                Eigen::Matrix<double, 2, 3>* j_pose,
                Eigen::Matrix<double, 2, 2>* j_line) {
  auto cost = LineFactor::Create(z, Eigen::Matrix2d::Identity());
  const double* params[2] = {pose.data(), line_w.data()};
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> jp;
  Eigen::Matrix<double, 2, 2, Eigen::RowMajor> jl;
  double* jac[2] = {jp.data(), jl.data()};
  if (!cost->Evaluate(params, r->data(), jac)) return false;
  *j_pose = jp;
  *j_line = jl;
  return r->allFinite();
}

// True if the observed segment (robot frame, seen from T) projected onto the
// feature's line lies within `gap` of one of its mapped segments.
bool NearMappedExtent(const SegmentMap& map, LandmarkId id,
                      const Eigen::Vector2d& line_w, const Eigen::Vector3d& T,
                      const LineObservation& obs, double gap) {
  const std::vector<Segment2>* segs = map.Segments(id);
  if (segs == nullptr || segs->empty()) return true;
  const Eigen::Vector2d dir(-std::sin(line_w(0)), std::cos(line_w(0)));
  const double ta = dir.dot(TransformPoint<double>(T, obs.endpoint_a));
  const double tb = dir.dot(TransformPoint<double>(T, obs.endpoint_b));
  const double lo = std::min(ta, tb), hi = std::max(ta, tb);
  for (const Segment2& s : *segs) {
    const double sa = dir.dot(s.a), sb = dir.dot(s.b);
    if (lo <= std::max(sa, sb) + gap && hi >= std::min(sa, sb) - gap)
      return true;
  }
  return false;
}

}  // namespace

bool LineSlamOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (!extraction.IsValid(error)) return false;
  if (!smoother.IsValid(error)) return false;
  if (!(gate_probability > 0 && gate_probability < 1)) {
    os << "gate_probability must be in (0, 1), got " << gate_probability;
  } else if (confirm_scans < 1) {
    os << "confirm_scans must be >= 1, got " << confirm_scans;
  } else if (tentative_max_age_scans < 1) {
    os << "tentative_max_age_scans must be >= 1, got "
       << tentative_max_age_scans;
  } else if (!(Finite(prefilter_alpha_rad) && prefilter_alpha_rad > 0 &&
               Finite(prefilter_d_m) && prefilter_d_m > 0)) {
    os << "prefilter bounds must be positive";
  } else if (!(Finite(extra_sigma_alpha_rad) && extra_sigma_alpha_rad >= 0 &&
               Finite(extra_sigma_d_m) && extra_sigma_d_m >= 0 &&
               Finite(tentative_sigma_alpha_rad) &&
               tentative_sigma_alpha_rad >= 0 && Finite(tentative_sigma_d_m) &&
               tentative_sigma_d_m >= 0)) {
    os << "extra and tentative sigmas must be >= 0";
  } else if (!(final_segment_max_offset_m > 0)) {  // +inf: keep every piece
    os << "final_segment_max_offset_m must be > 0, got "
       << final_segment_max_offset_m;
  } else if (!(Finite(wall_sigma_m) && wall_sigma_m >= 0)) {
    os << "wall_sigma_m must be finite and >= 0, got " << wall_sigma_m;
  } else if (!(Finite(segment_merge_gap_m) && segment_merge_gap_m >= 0 &&
               Finite(segment_gate_m) && segment_gate_m >= 0)) {
    os << "segment_merge_gap_m and segment_gate_m must be >= 0";
  } else {
    return true;
  }
  if (error != nullptr) *error = "LineSlamOptions: " + os.str();
  return false;
}

LineSlam::LineSlam(LineSlamOptions options)
    : options_(std::move(options)),
      smoother_(std::make_unique<Smoother>(options_.smoother)),
      segments_(options_.segment_merge_gap_m) {}

Status LineSlam::Start(const Eigen::Vector3d& T_w_0, const LaserScan& scan,
                       const Labeler* labels, bool known_association) {
  std::string error;
  if (!options_.IsValid(&error)) return Status::Error(error);
  if (last_pose_ >= 0) return Status::Error("LineSlam::Start called twice");
  if (known_association && labels == nullptr) {
    return Status::Error("LineSlam: known association needs labels");
  }
  Status s = smoother_->AddPose(0, T_w_0);
  if (!s.ok()) return s;
  last_pose_ = 0;
  return ProcessScan(0, scan, labels, known_association);
}

Status LineSlam::AddScan(const Eigen::Vector3d& T_prev_this,
                         const Eigen::Matrix3d& odometry_information,
                         const LaserScan& scan, const Labeler* labels,
                         bool known_association) {
  if (last_pose_ < 0) return Status::Error("LineSlam::AddScan before Start");
  if (finished_) return Status::Error("LineSlam::AddScan after Finish");
  if (known_association && labels == nullptr) {
    return Status::Error("LineSlam: known association needs labels");
  }
  if (!T_prev_this.allFinite()) {
    return Status::Error("scan " + std::to_string(last_pose_ + 1) +
                         ": odometry is not finite");
  }
  const PoseId id = last_pose_ + 1;
  Status s = smoother_->AddPose(
      id, Compose<double>(smoother_->Pose(last_pose_), T_prev_this));
  if (!s.ok()) return s;
  s = smoother_->AddRelativePose(last_pose_, id, T_prev_this,
                                 odometry_information);
  if (!s.ok()) {
    return Status::Error("scan " + std::to_string(id) + ": " + s.message());
  }
  last_pose_ = id;
  return ProcessScan(id, scan, labels, known_association);
}

void LineSlam::AddSegment(PoseId pose, LandmarkId id,
                          const LineObservation& obs) {
  Eigen::Vector3d T = smoother_->Pose(pose);
  segments_.Add(id, smoother_->Landmark(id),
                TransformPoint<double>(T, obs.endpoint_a),
                TransformPoint<double>(T, obs.endpoint_b));
  observed_segments_.push_back({pose, id, obs.endpoint_a, obs.endpoint_b});
}

Status LineSlam::AddObservation(PoseId pose, LandmarkId id,
                                const LineObservation& obs, int64_t label,
                                bool add_factor) {
  if (label >= 0) ++votes_[id][label];
  if (!add_factor) return Status::Ok();
  observed_by_[id].insert(pose);
  const Eigen::Matrix2d information = obs.covariance.inverse();
  Status s = smoother_->AddLineObservation(
      pose, id, obs.line, 0.5 * (information + information.transpose()));
  if (s.ok()) ++stats_.associated;
  return s;
}

Status LineSlam::Confirm(Tentative* t) {
  const LandmarkId id = next_id_++;
  Status s = smoother_->AddLandmark(id, LandmarkKind::kLine, &t->line_w);
  if (!s.ok()) return s;
  features_.push_back(id);
  ++stats_.confirmed;
  for (const Buffered& b : t->observations) {
    s = AddObservation(b.pose, id, b.obs, b.label, true);
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

LandmarkId LineSlam::MatchingFeature(const Tentative& t) const {
  const Buffered& b = t.observations.back();
  const Eigen::Vector3d T = smoother_->Pose(b.pose);
  const double gate = LineGate(options_.gate_probability);
  LandmarkId best = -1;
  double best_m = gate;
  for (LandmarkId id : features_) {
    bool seen_by_same_pose = false;
    for (const Buffered& o : t.observations) {
      // One factor per feature per scan: a feature this line's scans
      // already observed is a different line.
      auto v = observed_by_.find(id);
      if (v != observed_by_.end() && v->second.count(o.pose) != 0) {
        seen_by_same_pose = true;
      }
    }
    if (seen_by_same_pose) continue;
    const Eigen::Vector2d lw = smoother_->Landmark(id);
    Eigen::Vector2d r = ObserveLine<double>(T, lw) - b.obs.line;
    r(0) = WrapAngle(r(0));
    Eigen::Matrix2d S = 2.0 * b.obs.covariance;
    S(0, 0) +=
        options_.tentative_sigma_alpha_rad * options_.tentative_sigma_alpha_rad;
    S(1, 1) += options_.tentative_sigma_d_m * options_.tentative_sigma_d_m;
    const double m = LineMahalanobis(r, S);
    if (m < best_m && NearMappedExtent(segments_, id, lw, T, b.obs,
                                       options_.segment_gate_m)) {
      best_m = m;
      best = id;
    }
  }
  return best;
}

void AddWallModelError(const LineSlamOptions& options,
                       std::vector<LineObservation>* lines) {
  const Eigen::Matrix2d extra =
      Eigen::Vector2d(
          options.extra_sigma_alpha_rad * options.extra_sigma_alpha_rad,
          options.extra_sigma_d_m * options.extra_sigma_d_m)
          .asDiagonal();
  for (LineObservation& l : *lines) {
    l.covariance += extra;
    if (options.wall_sigma_m > 0) {
      l.covariance += WallDeviationCovariance(
          l.line, l.endpoint_a, l.endpoint_b, options.wall_sigma_m);
    }
  }
}

void LineSlam::ReprojectAll() {
  for (LandmarkId id : features_)
    segments_.Reproject(id, smoother_->Landmark(id));
}

Status LineSlam::ProcessScan(PoseId pose, const LaserScan& scan,
                             const Labeler* labels, bool known) {
  const int k = stats_.scans++;
  std::vector<LineObservation> lines;
  Status s = ExtractLines(scan, options_.extraction, &lines);
  if (!s.ok())
    return Status::Error("scan " + std::to_string(k) + ": " + s.message());
  AddWallModelError(options_, &lines);
  stats_.lines_extracted += static_cast<int>(lines.size());
  last_lines_ = lines;
  std::vector<int64_t> label(lines.size(), -1);
  if (labels != nullptr) {
    for (size_t i = 0; i < lines.size(); ++i) label[i] = (*labels)(k, lines[i]);
  }
  // Compose the new pose (Update with only odometry composes).
  smoother_->Update();
  Eigen::Vector3d T = smoother_->Pose(pose);
  // Per observation: the chosen feature (-1: none) and its distance.
  std::vector<LandmarkId> chosen(lines.size(), -1);
  std::vector<int> in_gate(lines.size(), 0);
  std::vector<char> added(lines.size(), 0);  // factor already added
  std::vector<double> chosen_m(lines.size(),
                               std::numeric_limits<double>::infinity());
  std::vector<LineObservation> segment_only;  // second segments of a feature
  std::vector<LandmarkId> segment_only_id;
  if (known) {
    for (size_t i = 0; i < lines.size(); ++i) {
      if (label[i] < 0) continue;
      auto it = known_ids_.find(label[i]);
      if (it == known_ids_.end()) {
        const LandmarkId id = next_id_++;
        const Eigen::Vector2d l_w = LineToWorld<double>(T, lines[i].line);
        s = smoother_->AddLandmark(id, LandmarkKind::kLine, &l_w);
        if (!s.ok()) return s;
        features_.push_back(id);
        ++stats_.confirmed;
        it = known_ids_.emplace(label[i], id).first;
      }
      chosen[i] = it->second;
      chosen_m[i] = 0.0;
    }
  } else if (!features_.empty() && !lines.empty()) {
    // Sequential nearest neighbour: the most certain association is made
    // first and the pose re-estimated with it (Update) before the next line
    // is gated, so one good wall tightens the gate of the others and a line
    // that only fits the uncertain prediction is not accepted.
    std::vector<char> done(lines.size(), 0);
    std::vector<LandmarkId> used;
    const double gate = LineGate(options_.gate_probability);
    for (size_t round = 0; round < lines.size(); ++round) {
      const Eigen::Vector3d T_now = smoother_->Pose(pose);
      std::vector<LandmarkId> candidates;
      for (LandmarkId id : features_) {
        const Eigen::Vector2d h =
            ObserveLine<double>(T_now, smoother_->Landmark(id));
        for (size_t i = 0; i < lines.size(); ++i) {
          if (done[i]) continue;
          if (std::abs(WrapAngle(h(0) - lines[i].line(0))) <
                  options_.prefilter_alpha_rad &&
              std::abs(h(1) - lines[i].line(1)) < options_.prefilter_d_m) {
            candidates.push_back(id);
            break;
          }
        }
      }
      if (candidates.empty()) break;
      Eigen::MatrixXd P;
      const bool have_cov =
          smoother_->MarginalCovariance({pose}, candidates, &P).ok();
      if (!have_cov) ++stats_.covariance_failures;
      const double position_sigma =
          have_cov ? std::sqrt(std::max(P(0, 0), P(1, 1))) : 0.0;
      for (size_t i = 0; i < lines.size(); ++i) {
        if (done[i]) continue;
        in_gate[i] = 0;
        chosen[i] = -1;
        chosen_m[i] = std::numeric_limits<double>::infinity();
      }
      for (size_t c = 0; c < candidates.size(); ++c) {
        const Eigen::Vector2d lw = smoother_->Landmark(candidates[c]);
        for (size_t i = 0; i < lines.size(); ++i) {
          if (done[i]) continue;
          Eigen::Vector2d r;
          Eigen::Matrix<double, 2, 3> jp;
          Eigen::Matrix2d jl;
          if (!Innovation(T_now, lw, lines[i].line, &r, &jp, &jl)) continue;
          if (std::abs(r(0)) > options_.prefilter_alpha_rad ||
              std::abs(r(1)) > options_.prefilter_d_m) {
            continue;
          }
          Eigen::Matrix2d S = lines[i].covariance;
          if (have_cov) {
            Eigen::Matrix<double, 2, 5> j;
            j << jp, jl;
            Eigen::Matrix<double, 5, 5> pj;
            const int o = 3 + 2 * static_cast<int>(c);
            pj.topLeftCorner<3, 3>() = P.topLeftCorner<3, 3>();
            pj.topRightCorner<3, 2>() = P.block<3, 2>(0, o);
            pj.bottomLeftCorner<2, 3>() = P.block<2, 3>(o, 0);
            pj.bottomRightCorner<2, 2>() = P.block<2, 2>(o, o);
            S += j * pj * j.transpose();
          }
          const double m = LineMahalanobis(r, S);
          if (!(m < gate)) continue;
          // The observed segment must lie near the feature's mapped extent:
          // parallel walls of other rooms and collinear walls far along the
          // line are different features.
          if (!NearMappedExtent(
                  segments_, candidates[c], lw, T_now, lines[i],
                  options_.segment_gate_m + 3.0 * position_sigma)) {
            continue;
          }
          ++in_gate[i];
          if (m < chosen_m[i]) {
            chosen_m[i] = m;
            chosen[i] = candidates[c];
          }
        }
      }
      // The most certain unambiguous association of this round.
      int best = -1;
      for (size_t i = 0; i < lines.size(); ++i) {
        if (done[i] || in_gate[i] != 1) continue;
        if (best < 0 || chosen_m[i] < chosen_m[best])
          best = static_cast<int>(i);
      }
      if (best < 0) break;
      done[best] = 1;
      if (std::find(used.begin(), used.end(), chosen[best]) != used.end()) {
        // A second segment of a feature already used in this scan (a wall
        // broken by a doorway): it goes to the segment map only.
        segment_only.push_back(lines[best]);
        segment_only_id.push_back(chosen[best]);
        chosen[best] = -2;
        ++stats_.duplicates_in_scan;
        continue;
      }
      used.push_back(chosen[best]);
      s = AddObservation(pose, chosen[best], lines[best], label[best], true);
      if (!s.ok()) {
        return Status::Error("scan " + std::to_string(k) + ": " + s.message());
      }
      added[best] = 1;
      smoother_->Update();
    }
    for (size_t i = 0; i < lines.size(); ++i) {
      if (done[i]) continue;
      if (in_gate[i] > 1) {
        // Ambiguous (two features in the gate): neither a factor nor a new
        // feature.
        chosen[i] = -3;
        ++stats_.ambiguous;
      } else {
        chosen[i] = -1;
      }
    }
  }
  // One factor per feature per scan: the nearest observation.
  for (size_t i = 0; i < lines.size(); ++i) {
    if (chosen[i] < 0) continue;
    for (size_t j = 0; j < lines.size(); ++j) {
      if (j == i || chosen[j] != chosen[i]) continue;
      if (chosen_m[j] < chosen_m[i] ||
          (chosen_m[j] == chosen_m[i] &&
           lines[j].num_points > lines[i].num_points) ||
          (chosen_m[j] == chosen_m[i] &&
           lines[j].num_points == lines[i].num_points && j < i)) {
        segment_only.push_back(lines[i]);
        segment_only_id.push_back(chosen[i]);
        chosen[i] = -2;  // segment only
        ++stats_.duplicates_in_scan;
        break;
      }
    }
  }
  for (size_t i = 0; i < lines.size(); ++i) {
    if (chosen[i] < 0 || added[i]) continue;
    s = AddObservation(pose, chosen[i], lines[i], label[i], true);
    if (!s.ok())
      return Status::Error("scan " + std::to_string(k) + ": " + s.message());
  }
  // Tentative features for the rest (NN mode only).
  T = smoother_->Pose(pose);
  if (!known) {
    std::vector<char> touched(tentatives_.size(), 0);
    const double same_line_gate = LineGate(options_.gate_probability);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (chosen[i] != -1) continue;
      // Two unmapped pieces of one line in this scan (a wall broken by a
      // doorway): only the larger starts or extends a tentative feature.
      bool smaller_piece = false;
      for (size_t j = 0; j < lines.size() && !smaller_piece; ++j) {
        if (j == i || chosen[j] != -1) continue;
        Eigen::Vector2d diff = lines[i].line - lines[j].line;
        diff(0) = WrapAngle(diff(0));
        const Eigen::Matrix2d S = lines[i].covariance + lines[j].covariance;
        smaller_piece = LineMahalanobis(diff, S) < same_line_gate &&
                        (lines[j].num_points > lines[i].num_points ||
                         (lines[j].num_points == lines[i].num_points && j < i));
      }
      if (smaller_piece) continue;
      const Eigen::Vector2d l_w = LineToWorld<double>(T, lines[i].line);
      int best = -1;
      double best_m = LineGate(options_.gate_probability);
      for (size_t t = 0; t < tentatives_.size(); ++t) {
        if (touched[t]) continue;
        const Eigen::Vector2d h = ObserveLine<double>(T, tentatives_[t].line_w);
        Eigen::Vector2d r = h - lines[i].line;
        r(0) = WrapAngle(r(0));
        Eigen::Matrix2d S =
            lines[i].covariance + tentatives_[t].first_covariance;
        S(0, 0) += options_.tentative_sigma_alpha_rad *
                   options_.tentative_sigma_alpha_rad;
        S(1, 1) += options_.tentative_sigma_d_m * options_.tentative_sigma_d_m;
        const double m = LineMahalanobis(r, S);
        if (m < best_m) {
          best_m = m;
          best = static_cast<int>(t);
        }
      }
      if (best < 0) {
        Tentative t;
        t.line_w = l_w;
        t.first_covariance = lines[i].covariance;
        t.observations.push_back({pose, lines[i], label[i]});
        t.scans_seen = 1;
        t.last_scan = k;
        tentatives_.push_back(t);
        touched.push_back(1);
        ++stats_.tentative_created;
      } else {
        Tentative& t = tentatives_[best];
        t.observations.push_back({pose, lines[i], label[i]});
        ++t.scans_seen;
        t.last_scan = k;
        touched[best] = 1;
      }
    }
    // Confirm or expire.
    std::vector<Tentative> keep;
    for (Tentative& t : tentatives_) {
      if (t.scans_seen >= options_.confirm_scans) {
        // A confirmed line that is an existing feature after all (its first
        // sightings were outside that feature's mapped extent, which has
        // grown since) joins it instead of duplicating it.
        const LandmarkId existing = MatchingFeature(t);
        if (existing >= 0) {
          for (const Buffered& b : t.observations) {
            s = AddObservation(b.pose, existing, b.obs, b.label, true);
            if (!s.ok()) {
              return Status::Error("scan " + std::to_string(k) + ": " +
                                   s.message());
            }
            AddSegment(b.pose, existing, b.obs);
          }
          ++stats_.joined_existing;
          continue;
        }
        s = Confirm(&t);
        if (!s.ok())
          return Status::Error("scan " + std::to_string(k) + ": " +
                               s.message());
        // Segments of the buffered observations.
        const LandmarkId id = features_.back();
        for (const Buffered& b : t.observations) AddSegment(b.pose, id, b.obs);
      } else if (k - t.last_scan >= options_.tentative_max_age_scans) {
        ++stats_.tentative_deleted;
      } else {
        keep.push_back(std::move(t));
      }
    }
    tentatives_ = std::move(keep);
  }
  smoother_->Update();
  ReprojectAll();
  for (size_t i = 0; i < lines.size(); ++i) {
    if (chosen[i] >= 0) AddSegment(pose, chosen[i], lines[i]);
  }
  for (size_t i = 0; i < segment_only.size(); ++i) {
    AddSegment(pose, segment_only_id[i], segment_only[i]);
  }
  return Status::Ok();
}

SolveSummary LineSlam::Finish() {
  SolveSummary summary = smoother_->Solve();
  finished_ = true;
  SegmentMap rebuilt(options_.segment_merge_gap_m);
  segments_dropped_ = 0;
  for (const ObservedSegment& o : observed_segments_) {
    // Defensive: LineSlam neither removes poses nor merges features.
    if (!smoother_->HasPose(o.pose) || !smoother_->HasLandmark(o.id)) {
      ++segments_dropped_;
      continue;
    }
    const Eigen::Vector3d T = smoother_->Pose(o.pose);
    const Eigen::Vector2d line = smoother_->Landmark(o.id);
    const Eigen::Vector2d a = TransformPoint<double>(T, o.a);
    const Eigen::Vector2d b = TransformPoint<double>(T, o.b);
    if ((ProjectOntoLine(a, line) - a).norm() >
            options_.final_segment_max_offset_m ||
        (ProjectOntoLine(b, line) - b).norm() >
            options_.final_segment_max_offset_m) {
      ++segments_dropped_;
      continue;
    }
    rebuilt.Add(o.id, line, a, b);
  }
  segments_ = std::move(rebuilt);
  return summary;
}

}  // namespace splam
