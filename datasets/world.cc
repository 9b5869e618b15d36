#include "datasets/world.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "datasets/internal/text_parser.h"
#include "factors/angle.h"

namespace splam {
namespace {

using internal::Quote;
using internal::Where;

bool Inside(const World& w, const Eigen::Vector2d& p) {
  return p(0) > w.bounds_min(0) && p(0) < w.bounds_max(0) &&
         p(1) > w.bounds_min(1) && p(1) < w.bounds_max(1);
}

// Groups walls into distinct infinite lines (same alpha and d to 1e-6).
void AssignLines(World* w) {
  w->line_of_wall.clear();
  w->lines.clear();
  for (const WorldWall& wall : w->walls) {
    const Eigen::Vector2d l = WallLine(wall);
    int found = -1;
    for (size_t j = 0; j < w->lines.size(); ++j) {
      if (std::abs(WrapAngle(l(0) - w->lines[j](0))) < 1e-6 &&
          std::abs(l(1) - w->lines[j](1)) < 1e-6) {
        found = static_cast<int>(j);
        break;
      }
      // d == 0 lines are the same line with alpha and alpha + pi.
      if (l(1) < 1e-6 && w->lines[j](1) < 1e-6 &&
          std::abs(WrapAngle(l(0) - w->lines[j](0) - kPi)) < 1e-6) {
        found = static_cast<int>(j);
        break;
      }
    }
    if (found < 0) {
      found = static_cast<int>(w->lines.size());
      w->lines.push_back(l);
    }
    w->line_of_wall.push_back(found);
  }
}

}  // namespace

Eigen::Vector2d WallLine(const WorldWall& wall) {
  const Eigen::Vector2d dir = (wall.b - wall.a).normalized();
  Eigen::Vector2d normal(-dir(1), dir(0));
  double d = normal.dot(wall.a);
  if (d < 0) {
    normal = -normal;
    d = -d;
  }
  return Eigen::Vector2d(WrapAngle(std::atan2(normal(1), normal(0))), d);
}

Status ParseWorld(const std::string& text, const std::string& source,
                  World* world) {
  if (world == nullptr) return Status::Error("ParseWorld: null world");
  std::istringstream in(text);
  internal::LineReader reader(in);
  World w;
  w.name = source;
  bool has_bounds = false, has_start = false;
  int start_line = 0;
  std::vector<std::pair<Eigen::Vector2d, int>> waypoint_lines;
  while (reader.Next()) {
    const auto& tokens = reader.tokens();
    const std::string where = Where(source, reader.line_number());
    const std::string tag(tokens[0]);
    int64_t ids[1];
    double v[4];
    Status s;
    if (tag == "bounds") {
      if (has_bounds) return Status::Error(where + ": second bounds line");
      s = internal::ParseFields(
          where, tokens, {"min_x", "min_y", "max_x", "max_y"}, 0, ids, v);
      if (!s.ok()) return s;
      if (!(v[0] < v[2] && v[1] < v[3])) {
        return Status::Error(where +
                             ": bounds need min_x < max_x and min_y < max_y");
      }
      w.bounds_min = Eigen::Vector2d(v[0], v[1]);
      w.bounds_max = Eigen::Vector2d(v[2], v[3]);
      has_bounds = true;
    } else if (tag == "start") {
      if (has_start) return Status::Error(where + ": second start line");
      s = internal::ParseFields(where, tokens, {"x", "y", "theta"}, 0, ids, v);
      if (!s.ok()) return s;
      w.start = Eigen::Vector3d(v[0], v[1], WrapAngle(v[2]));
      has_start = true;
      start_line = reader.line_number();
    } else if (tag == "wall") {
      s = internal::ParseFields(where, tokens, {"x1", "y1", "x2", "y2"}, 0, ids,
                                v);
      if (!s.ok()) return s;
      WorldWall wall{Eigen::Vector2d(v[0], v[1]), Eigen::Vector2d(v[2], v[3])};
      // |b - a|^2 must not overflow (walls longer than ~1.3e154 m), or
      // WallLine's normalisation gives a NaN line. Then d = n . a is finite
      // too: a difference below 1.3e154 needs end points below ~6e169 (the
      // spacing of doubles there is 1.3e154 / 2^52).
      const double squared_length = (wall.b - wall.a).squaredNorm();
      if (!std::isfinite(squared_length)) {
        return Status::Error(
            where + ": wall is too long: |b - a|^2 overflows a double");
      }
      if (std::sqrt(squared_length) < 1e-9) {
        return Status::Error(where + ": wall has zero length");
      }
      w.walls.push_back(wall);
    } else if (tag == "point" || tag == "target") {
      s = internal::ParseFields(where, tokens, {"id", "x", "y"}, 1, ids, v);
      if (!s.ok()) return s;
      auto& m = tag == "point" ? w.points : w.targets;
      if (!m.emplace(ids[0], Eigen::Vector2d(v[0], v[1])).second) {
        return Status::Error(where + ": duplicate " + tag + " id " +
                             std::to_string(ids[0]));
      }
    } else if (tag == "waypoint") {
      s = internal::ParseFields(where, tokens, {"x", "y"}, 0, ids, v);
      if (!s.ok()) return s;
      waypoint_lines.emplace_back(Eigen::Vector2d(v[0], v[1]),
                                  reader.line_number());
    } else {
      return Status::Error(where + ": unknown record " + Quote(tokens[0]) +
                           " (expected bounds, start, wall, point, target or "
                           "waypoint)");
    }
  }
  if (reader.read_error()) return Status::Error(source + ": read error");
  // Errors about the whole input name its last line.
  const std::string at_end = Where(source, std::max(1, reader.line_number()));
  if (!has_bounds) return Status::Error(at_end + ": missing 'bounds' line");
  if (!has_start) return Status::Error(at_end + ": missing 'start' line");
  if (w.walls.empty()) return Status::Error(at_end + ": no 'wall' lines");
  if (!Inside(w, w.start.head<2>())) {
    return Status::Error(Where(source, start_line) +
                         ": start is outside the bounds");
  }
  for (const auto& [p, line] : waypoint_lines) {
    if (!Inside(w, p)) {
      return Status::Error(Where(source, line) +
                           ": waypoint is outside the bounds");
    }
    w.waypoints.push_back(p);
  }
  AssignLines(&w);
  *world = std::move(w);
  return Status::Ok();
}

Status ReadWorld(const std::string& path, World* world) {
  std::ifstream in;
  Status s = internal::OpenForReading(path, &in);
  if (!s.ok()) return s;
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseWorld(buffer.str(), path, world);
}

std::string BuiltinWorldText(const std::string& name) {
  if (name == "office") {
    // 16 m x 10 m floor: an east-west corridor (y in [-1, 1]) with three
    // rooms above and two below, doorways 1 m wide.
    return R"(# office: a floor plan like thesis Fig. 5-12 (corridor, rooms, doorways)
bounds -8 -5 8 5
start -5.7 3.9 -1.5707963267948966
# outer walls
wall -8 -5 8 -5
wall 8 -5 8 5
wall 8 5 -8 5
wall -8 5 -8 -5
# corridor, north side: doorways at x in [-6.2, -5.2], [-1, 0], [4, 5]
wall -8 1 -6.2 1
wall -5.2 1 -1 1
wall 0 1 4 1
wall 5 1 8 1
# corridor, south side: doorways at x in [-3.5, -2.5], [2, 3]
wall -8 -1 -3.5 -1
wall -2.5 -1 2 -1
wall 3 -1 8 -1
# room dividers
wall -3 1 -3 5
wall 2.5 1 2.5 5
wall 0 -1 0 -5
# a cabinet in the south-east room
wall 5.5 -4.2 6.5 -4.2
wall 6.5 -4.2 6.5 -3.6
wall 6.5 -3.6 5.5 -3.6
wall 5.5 -3.6 5.5 -4.2
waypoint -5.7 0
waypoint 2.5 0
waypoint 2.5 -2.6
waypoint 4.5 -2.6
waypoint 4.5 -1.8
waypoint 2.5 -1.8
waypoint 2.5 0
waypoint -5.7 0
waypoint -5.7 3
)";
  }
  if (name == "divider") {
    // 20 m x 16 m (twice the office's area) split by an east-west wall with
    // two 2 m openings; two pillars.
    return R"(# divider: a room about twice as large split by a wall, like thesis Fig. 5-18
bounds -10 -8 10 8
start 0 -3 0
wall -10 -8 10 -8
wall 10 -8 10 8
wall 10 8 -10 8
wall -10 8 -10 -8
# the divider, openings at x in [-7, -5] and [5, 7]
wall -10 0 -7 0
wall -5 0 5 0
wall 7 0 10 0
# pillars
wall -2 -5 -1 -5
wall -1 -5 -1 -4
wall -1 -4 -2 -4
wall -2 -4 -2 -5
wall 1 4 2 4
wall 2 4 2 5
wall 2 5 1 5
wall 1 5 1 4
waypoint 6 -3
waypoint 6 3
waypoint -6 3
waypoint -6 -3
waypoint 0 -3
)";
  }
  return "";
}

Status BuiltinWorld(const std::string& name, World* world) {
  const std::string text = BuiltinWorldText(name);
  if (text.empty()) {
    return Status::Error("unknown built-in world '" + name +
                         "' (known: office, divider)");
  }
  return ParseWorld(text, name, world);
}

}  // namespace splam
