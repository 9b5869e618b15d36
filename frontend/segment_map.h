// Segment map Omega (thesis eq. 5.3-5.4): the observed extent of every line
// feature, as world-frame segments on its infinite line.
//
// A feature j with world line (alpha_j, d_j) keeps a set of disjoint
// segments. A new segment (end points in the world frame) is projected onto
// the feature's line and merged with every existing segment it overlaps (or
// comes within merge_gap_m of); otherwise it is added (eq. 5.3 and the text
// after it). When the line estimate changes, Reproject moves every end point
// onto the new line (eq. 5.4). Segments are stored by their end points; the
// overlap test uses the coordinate t along the line direction
// (-sin alpha, cos alpha).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <vector>

namespace splam {

struct Segment2 {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  double length() const { return (b - a).norm(); }
};

/// Eq. 5.4: p moved along the normal onto the line (alpha, d).
Eigen::Vector2d ProjectOntoLine(const Eigen::Vector2d& p,
                                const Eigen::Vector2d& line);

class SegmentMap {
 public:
  explicit SegmentMap(double merge_gap_m = 0.05) : merge_gap_m_(merge_gap_m) {}

  /// Adds an observed segment of feature `id` whose current world line is
  /// `line_w`; merges it with every segment of the feature it overlaps.
  void Add(int64_t id, const Eigen::Vector2d& line_w,
           const Eigen::Vector2d& a_w, const Eigen::Vector2d& b_w);
  /// Eq. 5.4 for every segment of `id` (and re-merges segments that the move
  /// made overlap). Unknown ids are ignored.
  void Reproject(int64_t id, const Eigen::Vector2d& line_w);
  void Remove(int64_t id);

  const std::map<int64_t, std::vector<Segment2>>& features() const {
    return features_;
  }
  const std::vector<Segment2>* Segments(int64_t id) const;
  int num_segments() const;
  /// Sum of segment lengths of feature id (0 for unknown ids).
  double Length(int64_t id) const;

 private:
  struct Stored {
    Eigen::Vector2d line;
    std::vector<Segment2> segments;
  };
  void Normalise(Stored* s);
  void Sync(int64_t id);

  double merge_gap_m_;
  std::map<int64_t, Stored> stored_;
  std::map<int64_t, std::vector<Segment2>> features_;  // mirror for readers
};

/// Pairs of segments of different features that cross: their interiors
/// intersect at a point at least margin_m from all four end points (where
/// two walls meet, one segment overshooting the other's end is not a
/// crossing). Two features of one wall mapped a few degrees apart cross; a
/// consistent map of a building has none. Only one way: two parallel or
/// collinear features of one wall (an exact duplicate) never cross, so a
/// map without crossings can still have duplicates. margin_m < 0 counts as
/// 0. O(segments^2).
int CountCrossings(const SegmentMap& map, double margin_m = 0.1);

}  // namespace splam
