#include "viz/map_svg.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "viz/svg.h"

namespace splam {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Box {
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = std::numeric_limits<double>::infinity();
  double max_x = -std::numeric_limits<double>::infinity();
  double max_y = -std::numeric_limits<double>::infinity();

  void Add(const Eigen::Vector2d& p) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return;
    min_x = std::min(min_x, p.x());
    min_y = std::min(min_y, p.y());
    max_x = std::max(max_x, p.x());
    max_y = std::max(max_y, p.y());
  }
  void Add(const Box& b) {
    if (b.empty()) return;
    Add(Eigen::Vector2d(b.min_x, b.min_y));
    Add(Eigen::Vector2d(b.max_x, b.max_y));
  }
  bool empty() const { return min_x > max_x; }
  double extent() const {
    return empty() ? 0.0 : std::max(max_x - min_x, max_y - min_y);
  }
};

// Pose order of the picture: graph.poses, or the estimate's ids if the graph
// lists none.
std::vector<PoseId> PoseOrder(const Graph& graph, const Estimate& estimate) {
  std::vector<PoseId> order;
  if (!graph.poses.empty()) {
    order.reserve(graph.poses.size());
    for (const PoseVertex& v : graph.poses) order.push_back(v.id);
  } else {
    order.reserve(estimate.poses.size());
    for (const auto& [id, pose] : estimate.poses) order.push_back(id);
  }
  return order;
}

// Positions along `order`; NaN where the estimate has no such pose.
std::vector<Eigen::Vector2d> Trajectory(const std::vector<PoseId>& order,
                                        const Estimate& estimate) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(order.size());
  for (PoseId id : order) {
    const auto it = estimate.poses.find(id);
    points.push_back(it == estimate.poses.end()
                         ? Eigen::Vector2d(kNaN, kNaN)
                         : Eigen::Vector2d(it->second.head<2>()));
  }
  return points;
}

// Point landmarks of the estimate (line landmarks hold (alpha, d), not x, y).
std::vector<std::pair<LandmarkId, Eigen::Vector2d>> PointLandmarks(
    const Estimate& estimate,
    const std::unordered_set<LandmarkId>& line_landmarks) {
  std::vector<std::pair<LandmarkId, Eigen::Vector2d>> points;
  for (const auto& [id, xy] : estimate.landmarks) {
    if (line_landmarks.count(id) == 0) points.emplace_back(id, xy);
  }
  return points;
}

Box BoxOf(const std::vector<Eigen::Vector2d>& trajectory,
          const std::vector<std::pair<LandmarkId, Eigen::Vector2d>>& points) {
  Box box;
  for (const Eigen::Vector2d& p : trajectory) box.Add(p);
  for (const auto& [id, p] : points) box.Add(p);
  return box;
}

bool Finite(const Eigen::Vector2d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y());
}

}  // namespace

bool MapSvgOptions::IsValid(std::string* error) const {
  if (width_px < 100 || width_px > 100000) {
    *error = "MapSvgOptions.width_px must be in [100, 100000], got " +
             std::to_string(width_px);
    return false;
  }
  if (!std::isfinite(covariance_sigma) || covariance_sigma <= 0) {
    *error = "MapSvgOptions.covariance_sigma must be finite and positive";
    return false;
  }
  return true;
}

Status RenderMapSvg(
    const Graph& graph, const Estimate* initial, const Estimate& estimate,
    const std::map<LandmarkId, Eigen::Matrix2d>* landmark_covariances,
    const MapSvgOptions& options, std::string* svg) {
  std::string error;
  if (!options.IsValid(&error)) return Status::Error(error);

  std::unordered_set<LandmarkId> line_landmarks;
  for (const LandmarkVertex& v : graph.landmarks) {
    if (v.kind == LandmarkKind::kLine) line_landmarks.insert(v.id);
  }
  const std::vector<PoseId> order = PoseOrder(graph, estimate);
  const std::vector<Eigen::Vector2d> trajectory = Trajectory(order, estimate);
  const auto landmarks = PointLandmarks(estimate, line_landmarks);

  std::vector<Eigen::Vector2d> initial_trajectory;
  std::vector<std::pair<LandmarkId, Eigen::Vector2d>> initial_landmarks;
  if (initial != nullptr) {
    initial_trajectory = Trajectory(order, *initial);
    initial_landmarks = PointLandmarks(*initial, line_landmarks);
  }

  // View: the estimate, plus the initial guess unless it is absurdly larger.
  Box box = BoxOf(trajectory, landmarks);
  const Box initial_box = BoxOf(initial_trajectory, initial_landmarks);
  if (box.empty() || initial_box.extent() <= 5.0 * box.extent()) {
    box.Add(initial_box);
  }
  SvgCanvas canvas(box.min_x, box.min_y, box.max_x, box.max_y,
                   options.width_px);
  const double ui = canvas.ui_scale();
  std::vector<LegendEntry> legend;

  // Back to front: initial guess, edges, ellipses, estimate, markers.
  bool any_initial = false;
  for (const Eigen::Vector2d& p : initial_trajectory) any_initial |= Finite(p);
  any_initial |= !initial_landmarks.empty();
  if (any_initial) {
    canvas.Polyline(initial_trajectory, options.initial_colour, 1.5 * ui, 0.6);
    for (const auto& [id, p] : initial_landmarks) {
      canvas.Circle(p, 2.5 * ui, options.initial_colour, 0.6);
    }
  }

  std::unordered_map<PoseId, size_t> index;
  index.reserve(order.size());
  for (size_t i = 0; i < order.size(); ++i) index.emplace(order[i], i);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> odometry, loops;
  for (const Edge& edge : graph.edges) {
    if (edge.kind != EdgeKind::kRelativePose) continue;
    const auto ia = index.find(edge.pose), ib = index.find(edge.other);
    if (ia == index.end() || ib == index.end() || ia->second == ib->second) {
      continue;
    }
    const Eigen::Vector2d& a = trajectory[ia->second];
    const Eigen::Vector2d& b = trajectory[ib->second];
    if (!Finite(a) || !Finite(b)) continue;
    const size_t gap = ia->second > ib->second ? ia->second - ib->second
                                               : ib->second - ia->second;
    (gap == 1 ? odometry : loops).emplace_back(a, b);
  }
  if (options.draw_odometry_edges && !odometry.empty()) {
    canvas.Segments(odometry, options.odometry_colour, 1.0 * ui, 0.8);
  }
  if (options.draw_loop_closures && !loops.empty()) {
    canvas.Segments(loops, options.loop_closure_colour, 1.2 * ui, 0.45);
  }

  int ellipses = 0;
  if (landmark_covariances != nullptr) {
    for (const auto& [id, p] : landmarks) {
      const auto it = landmark_covariances->find(id);
      if (it == landmark_covariances->end()) continue;
      ellipses += canvas.CovarianceEllipse(
          p, it->second, options.covariance_sigma, options.ellipse_colour,
          1.2 * ui, 0.9, options.ellipse_colour, 0.12);
    }
  }

  int drawn_poses = 0;
  for (const Eigen::Vector2d& p : trajectory) drawn_poses += Finite(p);
  canvas.Polyline(trajectory, options.estimate_colour, 2.0 * ui);
  for (const auto& [id, p] : landmarks) {
    canvas.Circle(p, 3.5 * ui, options.landmark_colour);
  }

  // Start and end markers on the first and last estimated poses, ringed in
  // white so that they stand out on the trajectory.
  const auto first = std::find_if(trajectory.begin(), trajectory.end(), Finite);
  const auto last =
      std::find_if(trajectory.rbegin(), trajectory.rend(), Finite);
  if (first != trajectory.end()) {
    canvas.Circle(*first, 7.5 * ui, "white");
    canvas.Circle(*first, 6.0 * ui, options.start_colour);
    if (&*last != &*first) {
      canvas.Circle(*last, 7.5 * ui, "white");
      canvas.Circle(*last, 6.0 * ui, options.end_colour);
    }
  }

  legend.push_back({options.estimate_colour, "estimate", LegendSymbol::kLine});
  if (any_initial) {
    legend.push_back(
        {options.initial_colour, "initial guess", LegendSymbol::kLine});
  }
  if (options.draw_odometry_edges && !odometry.empty()) {
    legend.push_back(
        {options.odometry_colour, "odometry edges", LegendSymbol::kLine});
  }
  if (options.draw_loop_closures && !loops.empty()) {
    legend.push_back({options.loop_closure_colour,
                      "loop closures (" + std::to_string(loops.size()) + ")",
                      LegendSymbol::kLine});
  }
  if (!landmarks.empty()) {
    legend.push_back({options.landmark_colour,
                      "landmarks (" + std::to_string(landmarks.size()) + ")",
                      LegendSymbol::kDot});
  }
  if (ellipses > 0) {
    char label[48];
    std::snprintf(label, sizeof(label), "%g\xCF\x83 covariance",
                  options.covariance_sigma);
    legend.push_back({options.ellipse_colour, label, LegendSymbol::kEllipse});
  }
  if (first != trajectory.end()) {
    legend.push_back({options.start_colour, "start", LegendSymbol::kDot});
    if (&*last != &*first) {
      legend.push_back({options.end_colour, "end", LegendSymbol::kDot});
    }
  }
  canvas.SetLegend(legend);

  auto count = [](size_t n, const std::string& noun) {
    return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
  };
  std::string subtitle = count(drawn_poses, "pose");
  if (!landmarks.empty())
    subtitle += ", " + count(landmarks.size(), "landmark");
  if (!loops.empty()) subtitle += ", " + count(loops.size(), "loop closure");
  canvas.SetTitle(options.title.empty() ? graph.source : options.title,
                  subtitle);
  canvas.EnableScaleBar();
  *svg = canvas.ToString();
  return Status::Ok();
}

Status WriteMapSvg(
    const std::string& path, const Graph& graph, const Estimate* initial,
    const Estimate& estimate,
    const std::map<LandmarkId, Eigen::Matrix2d>* landmark_covariances,
    const MapSvgOptions& options) {
  std::string svg;
  Status status = RenderMapSvg(graph, initial, estimate, landmark_covariances,
                               options, &svg);
  if (!status.ok()) {
    return Status::Error("cannot write map SVG '" + path +
                         "': " + status.message());
  }
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) {
    return Status::Error("cannot open '" + path +
                         "' for writing: " + std::strerror(errno));
  }
  file << svg;
  file.close();
  if (!file) return Status::Error("failed writing SVG to '" + path + "'");
  return Status::Ok();
}

}  // namespace splam
