#include "frontend/segment_map.h"

#include <algorithm>
#include <cmath>

namespace splam {

Eigen::Vector2d ProjectOntoLine(const Eigen::Vector2d& p,
                                const Eigen::Vector2d& line) {
  const Eigen::Vector2d n(std::cos(line(0)), std::sin(line(0)));
  return p + (line(1) - n.dot(p)) * n;
}

void SegmentMap::Normalise(Stored* s) {
  const Eigen::Vector2d n(std::cos(s->line(0)), std::sin(s->line(0)));
  const Eigen::Vector2d dir(-n(1), n(0));
  const Eigen::Vector2d foot = s->line(1) * n;
  struct Interval {
    double lo, hi;
  };
  std::vector<Interval> iv;
  iv.reserve(s->segments.size());
  for (const Segment2& seg : s->segments) {
    const double ta = dir.dot(seg.a - foot);
    const double tb = dir.dot(seg.b - foot);
    iv.push_back({std::min(ta, tb), std::max(ta, tb)});
  }
  std::sort(iv.begin(), iv.end(),
            [](const Interval& x, const Interval& y) { return x.lo < y.lo; });
  std::vector<Interval> merged;
  for (const Interval& i : iv) {
    if (!merged.empty() && i.lo <= merged.back().hi + merge_gap_m_) {
      merged.back().hi = std::max(merged.back().hi, i.hi);
    } else {
      merged.push_back(i);
    }
  }
  s->segments.clear();
  for (const Interval& i : merged) {
    s->segments.push_back({foot + i.lo * dir, foot + i.hi * dir});
  }
}

void SegmentMap::Sync(int64_t id) {
  auto it = stored_.find(id);
  if (it == stored_.end()) {
    features_.erase(id);
  } else {
    features_[id] = it->second.segments;
  }
}

void SegmentMap::Add(int64_t id, const Eigen::Vector2d& line_w,
                     const Eigen::Vector2d& a_w, const Eigen::Vector2d& b_w) {
  Stored& s = stored_[id];
  // Existing segments follow the newest line estimate first (eq. 5.4).
  s.line = line_w;
  for (Segment2& seg : s.segments) {
    seg.a = ProjectOntoLine(seg.a, line_w);
    seg.b = ProjectOntoLine(seg.b, line_w);
  }
  s.segments.push_back(
      {ProjectOntoLine(a_w, line_w), ProjectOntoLine(b_w, line_w)});
  Normalise(&s);
  Sync(id);
}

void SegmentMap::Reproject(int64_t id, const Eigen::Vector2d& line_w) {
  auto it = stored_.find(id);
  if (it == stored_.end()) return;
  it->second.line = line_w;
  for (Segment2& seg : it->second.segments) {
    seg.a = ProjectOntoLine(seg.a, line_w);
    seg.b = ProjectOntoLine(seg.b, line_w);
  }
  Normalise(&it->second);
  Sync(id);
}

void SegmentMap::Remove(int64_t id) {
  stored_.erase(id);
  features_.erase(id);
}

const std::vector<Segment2>* SegmentMap::Segments(int64_t id) const {
  auto it = features_.find(id);
  return it == features_.end() ? nullptr : &it->second;
}

int SegmentMap::num_segments() const {
  int n = 0;
  for (const auto& [id, segs] : features_) n += static_cast<int>(segs.size());
  return n;
}

double SegmentMap::Length(int64_t id) const {
  const auto* segs = Segments(id);
  double sum = 0;
  if (segs != nullptr) {
    for (const Segment2& s : *segs) sum += s.length();
  }
  return sum;
}

int CountCrossings(const SegmentMap& map, double margin_m) {
  struct Item {
    int64_t id;
    Segment2 s;
  };
  std::vector<Item> all;
  for (const auto& [id, segs] : map.features()) {
    for (const Segment2& s : segs) all.push_back({id, s});
  }
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u(0) * v(1) - u(1) * v(0);
  };
  margin_m = std::max(margin_m, 0.0);
  int crossings = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    const Eigen::Vector2d p = all[i].s.a, r = all[i].s.b - all[i].s.a;
    const double lr = r.norm();
    for (size_t j = i + 1; j < all.size(); ++j) {
      if (all[j].id == all[i].id) continue;
      const Eigen::Vector2d q = all[j].s.a, v = all[j].s.b - all[j].s.a;
      const double lv = v.norm();
      const double denom = cross(r, v);
      // Parallel (or a degenerate segment): no single crossing point.
      if (std::abs(denom) <= 1e-12 * lr * lv || lr <= 0 || lv <= 0) continue;
      const double t = cross(q - p, v) / denom;  // along r, in [0, 1]
      const double u = cross(q - p, r) / denom;  // along v
      if (t * lr >= margin_m && (1 - t) * lr >= margin_m &&
          u * lv >= margin_m && (1 - u) * lv >= margin_m) {
        ++crossings;
      }
    }
  }
  return crossings;
}

}  // namespace splam
