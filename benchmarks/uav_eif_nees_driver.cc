// Consistency of ONE UAV camera update (issue 6): the scenario's prior
// (30 m x 15 m horizontal at a random orientation, 15 m vertical, 1 sigma),
// the truth drawn from it, one measurement from a UAV at 200 m whose
// footprint centre lies `offset` metres from the prior mean, banked pi/6
// (nadir 115 m away) or level (nadir = footprint centre). Prints the mean
// NEES per dof of the updated estimate over all draws and over the draws
// whose truth is in view, for the EIF linearised at the estimate and the
// statistically linearised one (solvers/eif.h).
//
//   build/benchmarks/uav_eif_nees_driver [draws=20000] [seed=3]
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "factors/se2.h"
#include "factors/uav_camera.h"
#include "solvers/eif.h"

namespace splam {
namespace {

int Main(int argc, char** argv) {
  const int draws = argc > 1 ? std::atoi(argv[1]) : 20000;
  const uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 3;
  const double sigma = kPi / 36;
  std::printf(
      "| offset [m] | bank | linearisation | NEES/dof, all draws | "
      "NEES/dof, in view | in view |\n|---:|---:|---|---:|---:|---:|\n");
  for (double offset : {2.0, 10.0, 20.0, 40.0}) {
    for (double bank : {kPi / 6, 0.0}) {
      for (EifLinearisation linearisation :
           {EifLinearisation::kAtEstimate, EifLinearisation::kStatistical}) {
        std::mt19937_64 rng(seed);
        std::normal_distribution<double> n01(0.0, 1.0);
        double all = 0.0, in_view = 0.0;
        int n_all = 0, n_in_view = 0;
        for (int k = 0; k < draws; ++k) {
          const Eigen::Matrix2d R = Rotation2(2.0 * kPi * (k % 1000) / 1000.0);
          Eigen::Vector3d truth = Eigen::Vector3d::Zero();
          truth.head<2>() = R * Eigen::Vector2d(30 * n01(rng), 15 * n01(rng));
          truth(2) = 15 * n01(rng);
          Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
          P.topLeftCorner<2, 2>() =
              R * Eigen::Vector2d(900, 225).asDiagonal() * R.transpose();
          P(2, 2) = 225;
          Vector6<double> uav;
          uav << 0, 0, 200, bank, 0, 0.7 * k;
          const Eigen::Vector2d c = CameraFootprintCentre<double>(uav, 0.0);
          uav(0) += offset * std::cos(1.3 * k) - c(0);
          uav(1) += offset * std::sin(1.3 * k) - c(1);
          const Eigen::Vector2d h = ObserveUavCamera<double>(uav, truth);
          CameraObservation o;
          o.target = 0;
          o.sensor_state = uav;
          o.z << WrapAngle(h(0) + sigma * n01(rng)), h(1) + sigma * n01(rng);
          o.sigma_rad = sigma;
          EifOptions options;
          options.linearisation = linearisation;
          UavTargetEif eif(options);
          int id;
          if (!eif.AddTarget(Eigen::Vector3d::Zero(), P.inverse(), &id).ok() ||
              !eif.Update({o}).ok()) {
            continue;
          }
          const Eigen::Vector3d e = eif.mean(id) - truth;
          const double nees = e.dot(eif.information(id) * e) / 3.0;
          all += nees;
          ++n_all;
          if (UavCameraSees(uav, truth, kPi / 12)) {
            in_view += nees;
            ++n_in_view;
          }
        }
        std::printf("| %g | %s | %s | %.3f | %.3f | %d |\n", offset,
                    bank > 0 ? "pi/6" : "0",
                    linearisation == EifLinearisation::kAtEstimate
                        ? "estimate"
                        : "statistical",
                    all / std::max(n_all, 1), in_view / std::max(n_in_view, 1),
                    n_in_view);
      }
    }
  }
  return 0;
}

}  // namespace
}  // namespace splam

int main(int argc, char** argv) { return splam::Main(argc, argv); }
