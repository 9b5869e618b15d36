// Embedding splam in your own SLAM stack: add poses, landmarks and factors by
// id, update incrementally, read the estimate and a marginal covariance.
#include <cmath>
#include <cstdio>

#include "solvers/smoother.h"

int main() {
  splam::Smoother smoother;  // default options; the first pose fixes the gauge

  // Odometry: 1 m forward then a 90 degree left turn, four times (a square),
  // information = inverse covariance (sigma 0.1 m, 0.05 rad).
  const Eigen::Matrix3d odometry_information =
      Eigen::Vector3d(100.0, 100.0, 400.0).asDiagonal();
  const Eigen::Vector3d step(1.0, 0.0, M_PI / 2);
  smoother.AddPose(0, Eigen::Vector3d::Zero());
  smoother.AddLandmark(
      100,
      splam::LandmarkKind::kPoint);  // initialised from its first observation
  for (int i = 1; i <= 4; ++i) {
    smoother.AddPose(
        i, Eigen::Vector3d::Zero());  // guess is replaced by composition
    splam::Status s =
        smoother.AddRelativePose(i - 1, i, step, odometry_information);
    if (!s.ok()) {
      std::fprintf(stderr, "error: %s\n", s.message().c_str());
      return 1;
    }
    // Every pose sees the landmark at the square's centre, (0.5, 0.5) in
    // the world, as range-bearing (sigma 0.05 m, 0.02 rad).
    const Eigen::Vector3d T_w_i = smoother.Pose(i - 1);
    const Eigen::Vector2d d = Eigen::Vector2d(0.5, 0.5) - T_w_i.head<2>();
    const double bearing = std::atan2(d.y(), d.x()) - T_w_i.z();
    smoother.AddRangeBearing(i - 1, 100, d.norm(), bearing,
                             Eigen::Vector2d(400.0, 2500.0).asDiagonal());
    const splam::UpdateSummary u = smoother.Update();
    std::printf("step %d: %s update, %.2f ms\n", i,
                splam::UpdateKindName(u.kind), u.milliseconds);
  }
  // Loop closure: pose 4 is pose 0 again.
  smoother.AddRelativePose(0, 4, Eigen::Vector3d(0.05, -0.02, 0.0),
                           odometry_information);
  smoother.Update();

  const Eigen::Vector3d T_w_4 = smoother.Pose(4);
  std::printf(
      "pose 4: x %.3f y %.3f theta %.3f; landmark 100 at (%.3f, %.3f)\n",
      T_w_4.x(), T_w_4.y(), T_w_4.z(), smoother.Landmark(100).x(),
      smoother.Landmark(100).y());
  Eigen::MatrixXd covariance;
  splam::Status s = smoother.MarginalCovariance({4}, {100}, &covariance);
  if (!s.ok()) {
    std::fprintf(stderr, "error: %s\n", s.message().c_str());
    return 1;
  }
  std::printf("marginal covariance of {pose 4, landmark 100} (5x5):\n");
  for (int r = 0; r < covariance.rows(); ++r) {
    for (int c = 0; c < covariance.cols(); ++c)
      std::printf(" %10.3e", covariance(r, c));
    std::printf("\n");
  }
  return 0;
}
