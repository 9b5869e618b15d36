// World: a plain-text polygon world for the laser simulations (thesis 5.7).
//
// Format (one record per line, '#' starts a comment, blank lines skipped,
// lengths in metres, angles in radians, world frame x right / y up):
//   bounds  MIN_X MIN_Y MAX_X MAX_Y   free-space bounds (required, once)
//   start   X Y THETA                 start pose T_world_robot (required, once)
//   wall    X1 Y1 X2 Y2               a wall segment (at least one; length > 0)
//   point   ID X Y                    optional point landmark (unique id)
//   target  ID X Y                    optional target (unique id)
//   waypoint X Y                      optional route for the simulated robot,
//                                     followed in order and then repeated
// Every error names "source:line:" and what was expected (a missing record
// names the last line). The start pose and the waypoints must lie inside the
// bounds; a wall must have a finite length > 0 and a finite line (walls
// longer than ~1e154 m, whose |b - a|^2 overflows, are rejected).
//
// Walls on one infinite line (a corridor wall broken by doorways) share a
// line: `line_of_wall[i]` numbers the distinct infinite lines (alpha, d) of
// the walls, so that a simulation knows which line feature a beam hit.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "factors/status.h"

namespace splam {

struct WorldWall {
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
};

struct World {
  std::string name;
  Eigen::Vector2d bounds_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d bounds_max = Eigen::Vector2d::Zero();
  Eigen::Vector3d start = Eigen::Vector3d::Zero();
  std::vector<WorldWall> walls;
  std::map<int64_t, Eigen::Vector2d> points;
  std::map<int64_t, Eigen::Vector2d> targets;
  std::vector<Eigen::Vector2d> waypoints;

  /// Filled by ParseWorld: the line index of every wall, and each line's
  /// world (alpha, d >= 0).
  std::vector<int> line_of_wall;
  std::vector<Eigen::Vector2d> lines;
};

/// The infinite line (alpha in (-pi, pi], d >= 0) through a wall.
Eigen::Vector2d WallLine(const WorldWall& wall);

/// Parses the format above. `source` names the input in errors.
Status ParseWorld(const std::string& text, const std::string& source,
                  World* world);
/// Reads a world file.
Status ReadWorld(const std::string& path, World* world);

/// Built-in worlds: "office" (a floor plan like thesis Fig. 5-12: corridor,
/// five rooms, doorways, start [-5.7, 3.9, -pi/2]) and "divider" (a room
/// about twice as large split by a wall with two openings, like Fig. 5-18,
/// start [0, -3, 0]). Returns the world file text, empty for unknown names.
std::string BuiltinWorldText(const std::string& name);
/// Parses a built-in world; error for unknown names (listing the known ones).
Status BuiltinWorld(const std::string& name, World* world);

}  // namespace splam
