// UAV camera and kinematics (thesis 3.8.2, eq. 3.29-3.36): the analytic
// target Jacobian against autodiff and numeric differences, footprint and
// field-of-view geometry cases, the coordinated turn.
#include "factors/uav_camera.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <random>

#include "factors/motion_model.h"

namespace splam {
namespace {

Vector6<double> Uav(double x, double y, double z, double roll, double pitch,
                    double yaw) {
  Vector6<double> s;
  s << x, y, z, roll, pitch, yaw;
  return s;
}

TEST(UavCameraTest, JacobianMatchesAutodiffAndNumericDifferences) {
  using Jet = ceres::Jet<double, 3>;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 300; ++i) {
    const Vector6<double> uav =
        Uav(300 * u(rng), 300 * u(rng), 200 + 50 * u(rng), 0.5 * u(rng),
            0.2 * u(rng), kPi * u(rng));
    Eigen::Vector3d target(300 * u(rng), 300 * u(rng), 20 * u(rng));
    if (i % 25 == 0) {
      // Near the footprint centre and near the azimuth wrap (target behind
      // along -x).
      target.head<2>() = CameraFootprintCentre<double>(uav, target(2)) +
                         Eigen::Vector2d(0.5, -0.3);
    } else if (i % 25 == 1) {
      target = Eigen::Vector3d(uav(0) - 120, uav(1) + 1e-6, 0);
    }
    const Eigen::Matrix<double, 2, 3> H =
        UavCameraTargetJacobian<double>(uav, target);
    const Vector6<Jet> uav_jet = uav.cast<Jet>();
    const Vector3<Jet> t_jet(Jet(target(0), 0), Jet(target(1), 1),
                             Jet(target(2), 2));
    const Vector2<Jet> h = ObserveUavCamera<Jet>(uav_jet, t_jet);
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(H(r, c), h(r).v(c), 1e-10 * (1 + std::abs(h(r).v(c))))
            << i << " " << r << c;
        // Central differences (azimuth wrapped).
        const double step = 1e-4;
        Eigen::Vector3d tp = target, tm = target;
        tp(c) += step;
        tm(c) -= step;
        const double diff =
            r == 0 ? WrapAngle(ObserveUavCamera<double>(uav, tp)(0) -
                               ObserveUavCamera<double>(uav, tm)(0))
                   : ObserveUavCamera<double>(uav, tp)(1) -
                         ObserveUavCamera<double>(uav, tm)(1);
        EXPECT_NEAR(H(r, c), diff / (2 * step), 1e-6 * (1 + std::abs(H(r, c))))
            << i << " " << r << c;
      }
    }
  }
}

TEST(UavCameraTest, FootprintShiftsWithRollAndPitch) {
  const double h = 200.0;
  // Level: the footprint is centred below the UAV; elevation -pi/2 there.
  Vector6<double> uav = Uav(10, 20, h, 0, 0, 0.3);
  EXPECT_NEAR(
      (CameraFootprintCentre<double>(uav, 0.0) - Eigen::Vector2d(10, 20))
          .norm(),
      0.0, 1e-12);
  // Banked right (+roll) heading +x: the camera faces left (+y) by
  // h tan(roll) (eq. 3.36).
  uav = Uav(0, 0, h, kPi / 6, 0, 0);
  const Eigen::Vector2d c = CameraFootprintCentre<double>(uav, 0.0);
  EXPECT_NEAR(c.x(), 0.0, 1e-9);
  EXPECT_NEAR(c.y(), h * std::tan(kPi / 6), 1e-9);
  EXPECT_NEAR(
      ObserveUavCamera<double>(uav, Eigen::Vector3d(c.x(), c.y() + 1e-9, 0))(1),
      -kPi / 2, 1e-9);
  // Heading +y, banked left (-roll): the camera faces right, +x.
  uav = Uav(0, 0, h, -kPi / 6, 0, kPi / 2);
  EXPECT_NEAR((CameraFootprintCentre<double>(uav, 0.0) -
               Eigen::Vector2d(h * std::tan(kPi / 6), 0))
                  .norm(),
              0.0, 1e-9);
  // Nose down (+pitch) heading +x: the camera faces back.
  uav = Uav(0, 0, h, 0, 0.1, 0);
  EXPECT_NEAR((CameraFootprintCentre<double>(uav, 0.0) -
               Eigen::Vector2d(-h * std::tan(0.1), 0))
                  .norm(),
              0.0, 1e-9);
  // The offset scales with the height above the target's plane.
  EXPECT_NEAR(CameraFootprintOffset<double>(50.0, 0.0, 0.1, 0.0).x(),
              50.0 * std::tan(0.1), 1e-12);
}

TEST(UavCameraTest, FieldOfViewIsTheShiftedDisc) {
  const double h = 250.0, fov = kPi / 12, radius = h * std::tan(fov);
  const Vector6<double> uav = Uav(100, -50, h, kPi / 6, 0, 0.7);
  const Eigen::Vector2d c = CameraFootprintCentre<double>(uav, 0.0);
  for (int k = 0; k < 12; ++k) {
    const double a = 2 * kPi * k / 12;
    const Eigen::Vector2d dir(std::cos(a), std::sin(a));
    const Eigen::Vector2d in = c + (radius - 0.5) * dir;
    const Eigen::Vector2d out = c + (radius + 0.5) * dir;
    EXPECT_TRUE(UavCameraSees(uav, Eigen::Vector3d(in.x(), in.y(), 0), fov))
        << k;
    EXPECT_FALSE(UavCameraSees(uav, Eigen::Vector3d(out.x(), out.y(), 0), fov))
        << k;
  }
  // Level flight at 250 m does not see a target 100 m to the side; banked
  // towards it (camera facing it) it does.
  const Eigen::Vector3d side(0, 100, 0);  // left of a UAV heading +x
  EXPECT_FALSE(UavCameraSees(Uav(0, 0, h, 0, 0, 0), side, fov));
  EXPECT_TRUE(
      UavCameraSees(Uav(0, 0, h, std::atan(100.0 / h), 0, 0), side, fov));
  EXPECT_FALSE(
      UavCameraSees(Uav(0, 0, h, -std::atan(100.0 / h), 0, 0), side, fov));
  // A target at or above the UAV is never seen.
  EXPECT_FALSE(
      UavCameraSees(Uav(0, 0, h, 0, 0, 0), Eigen::Vector3d(0, 0, h), fov));
}

TEST(UavCameraTest, CoordinatedTurnIsACircleOfRadiusVSquaredOverGTanBank) {
  // Eq. 3.32: +roll turns right (clockwise) at g tan(roll) / v.
  const double v = 30.0, bank = kPi / 6;
  const double omega = CoordinatedTurnRate<double>(bank, v);
  EXPECT_NEAR(omega, -kGravityMps2 * std::tan(bank) / v, 1e-15);
  EXPECT_LT(omega, 0.0);
  // One full turn in fine sub-steps of eq. 3.27 returns to the start and
  // stays on a circle of radius v^2 / (g tan(bank)).
  const double radius = v * v / (kGravityMps2 * std::tan(bank));
  const int n = 20000;
  const double dt = 2 * kPi / std::abs(omega) / n;
  Eigen::Vector3d pose(0, 0, 0);
  // Centre to the right of the start (heading +x, turning clockwise).
  const Eigen::Vector2d centre(0, -radius);
  for (int i = 0; i < n; ++i) {
    pose = UnicycleStep<double>(pose, v, omega, dt);
    EXPECT_NEAR((pose.head<2>() - centre).norm(), radius, 0.05 * radius * 0.01);
  }
  EXPECT_NEAR(pose.head<2>().norm(), 0.0, 0.05);
}

}  // namespace
}  // namespace splam
