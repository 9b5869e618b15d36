// A small noisy pose graph simulator shared by the solver tests.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <vector>

#include "factors/graph.h"
#include "factors/se2.h"

namespace splam {
namespace testing_sim {

// A noisy simulated pose graph: a random walk with odometry between
// consecutive poses and loop closures to earlier poses within `loop_radius`
// metres; optional point landmarks observed as robot-frame points.
struct Simulated {
  Graph graph;
  std::vector<Eigen::Vector3d> truth;
};

inline Simulated Simulate(int num_poses, int max_loops_per_pose,
                          int num_landmarks, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Eigen::Vector3d sigma(0.05, 0.05, 0.02);
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  // Off-diagonal information on purpose (whitening must use L^T).
  information << 400, 50, 20, 50, 300, 10, 20, 10, 2500;
  Eigen::Matrix3d cov = information.inverse();
  Eigen::Matrix3d chol = cov.llt().matrixL();
  Simulated s;
  s.graph.source = "simulated";
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();
  for (int i = 0; i < num_poses; ++i) {
    if (i > 0) {
      const double turn = (i % 25 < 10) ? 0.3 : 0.0;
      pose = Compose<double>(pose, Eigen::Vector3d(1.0, 0.0, turn));
    }
    s.truth.push_back(pose);
    PoseVertex v;
    v.id = i;
    s.graph.poses.push_back(v);
  }
  auto noisy_between = [&](int a, int b) {
    Eigen::Vector3d noise(n01(rng), n01(rng), n01(rng));
    return Compose<double>(Between<double>(s.truth[a], s.truth[b]),
                           Eigen::Vector3d(chol * noise));
  };
  std::vector<Eigen::Vector2d> landmarks;
  for (int j = 0; j < num_landmarks; ++j) {
    landmarks.emplace_back(-5.0 + 15.0 * u01(rng), -5.0 + 15.0 * u01(rng));
    LandmarkVertex l;
    l.id = 100000 + j;
    s.graph.landmarks.push_back(l);
  }
  const Eigen::Matrix2d point_information =
      (Eigen::Matrix2d() << 100, 20, 20, 80).finished();
  const Eigen::Matrix2d point_chol =
      Eigen::Matrix2d(point_information.inverse()).llt().matrixL();
  for (int i = 1; i < num_poses; ++i) {
    Edge e;
    e.kind = EdgeKind::kRelativePose;
    e.pose = i - 1;
    e.other = i;
    e.measurement = noisy_between(i - 1, i);
    e.information = information;
    s.graph.edges.push_back(e);
    int loops = 0;
    for (int j = 0; j + 10 < i && loops < max_loops_per_pose; ++j) {
      if ((s.truth[i].head<2>() - s.truth[j].head<2>()).norm() < 1.5 &&
          u01(rng) < 0.5) {
        e.pose = j;
        e.other = i;
        e.measurement = noisy_between(j, i);
        s.graph.edges.push_back(e);
        ++loops;
      }
    }
    for (int j = 0; j < num_landmarks; ++j) {
      const Eigen::Vector2d p =
          InverseTransformPoint<double>(s.truth[i], landmarks[j]);
      if (p.norm() > 4.0) continue;
      Edge o;
      o.kind = EdgeKind::kPoint;
      o.pose = i;
      o.other = 100000 + j;
      o.measurement.head<2>() =
          p + point_chol * Eigen::Vector2d(n01(rng), n01(rng));
      o.information.topLeftCorner<2, 2>() = point_information;
      s.graph.edges.push_back(o);
    }
  }
  // Initial guess: odometry composed from the first pose.
  s.graph.poses[0].has_initial = true;
  s.graph.poses[0].initial = Eigen::Vector3d::Zero();
  for (const Edge& e : s.graph.edges) {
    if (e.kind == EdgeKind::kRelativePose && e.other == e.pose + 1) {
      s.graph.poses[e.other].initial =
          Compose<double>(s.graph.poses[e.pose].initial, e.measurement);
      s.graph.poses[e.other].has_initial = true;
    }
  }
  return s;
}

}  // namespace testing_sim
}  // namespace splam
