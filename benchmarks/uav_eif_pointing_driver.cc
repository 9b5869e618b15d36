// Consistency of the UAV camera EIF over a SEQUENCE of pointed views
// (issue 6): the scenario's prior (30 m x 15 m x 15 m, 1 sigma, axis-aligned),
// the truth drawn from it, 10 steps of a UAV at 200 m with a random heading
// whose footprint centre is put at the current estimate +- 30 m (1 sigma),
// as a planner pointing the camera at the estimate would. Detections update
// the statistically linearised EIF (solvers/eif.h); misses are fused or not.
// Prints the final ANEES (3 dof) and NEES quantiles per bank mode: level,
// uniform in +-pi/6, |bank| fixed at pi/12 and pi/6 (nadir 0, up to 115 m,
// 54 m and 115 m from the footprint centre).
//
//   build/benchmarks/uav_eif_pointing_driver [runs=400] [seed=12]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "factors/angle.h"
#include "factors/uav_camera.h"
#include "solvers/eif.h"

namespace splam {
namespace {

struct BankMode {
  const char* name;
  double max_bank;
  bool fixed_magnitude;
};

int Main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 400;
  const uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 12;
  if (runs < 10) {
    std::fprintf(stderr, "uav_eif_pointing_driver: runs must be >= 10\n");
    return 2;
  }
  const int steps = 10;
  const double fov = kPi / 12.0, sigma = kPi / 36.0, altitude = 200.0;
  const Eigen::Vector3d sd_prior(30.0, 15.0, 15.0);
  std::printf(
      "| bank | misses | ANEES (3 dof) | median NEES | p90 | max | detections "
      "| rejected misses |\n|---|---|---:|---:|---:|---:|---:|---:|\n");
  for (const BankMode& mode : {BankMode{"level", 0.0, true},
                               BankMode{"uniform +-pi/6", kPi / 6.0, false},
                               BankMode{"abs(bank) = pi/12", kPi / 12.0, true},
                               BankMode{"abs(bank) = pi/6", kPi / 6.0, true}}) {
    for (bool misses : {false, true}) {
      std::mt19937_64 rng(seed);
      std::normal_distribution<double> n01(0.0, 1.0);
      std::uniform_real_distribution<double> angle(-kPi, kPi);
      std::uniform_real_distribution<double> uniform(-1.0, 1.0);
      std::vector<double> nees;
      int detections = 0, rejected = 0;
      for (int run = 0; run < runs; ++run) {
        const Eigen::Vector3d truth = sd_prior.cwiseProduct(
            Eigen::Vector3d(n01(rng), n01(rng), n01(rng)));
        EifOptions options;
        options.linearisation = EifLinearisation::kStatistical;
        UavTargetEif eif(options);
        int id;
        const Eigen::Matrix3d prior =
            sd_prior.cwiseInverse().cwiseAbs2().asDiagonal();
        if (!eif.AddTarget(Eigen::Vector3d::Zero(), prior, &id).ok()) return 1;
        for (int step = 0; step < steps; ++step) {
          const Eigen::Vector2d centre =
              eif.mean(id).head<2>() +
              30.0 * Eigen::Vector2d(n01(rng), n01(rng));
          const double u = uniform(rng);
          const double bank = mode.fixed_magnitude
                                  ? (u > 0.0 ? mode.max_bank : -mode.max_bank)
                                  : u * mode.max_bank;
          Vector6<double> uav = UavState<double>(
              Eigen::Vector3d(0.0, 0.0, angle(rng)), altitude, bank, 0.0);
          uav.head<2>() =
              centre - CameraFootprintCentre<double>(uav, eif.mean(id)(2));
          if (UavCameraSees(uav, truth, fov)) {
            CameraObservation o;
            o.target = id;
            o.sensor_state = uav;
            const Eigen::Vector2d h = ObserveUavCamera<double>(uav, truth);
            o.z << WrapAngle(h(0) + sigma * n01(rng)), h(1) + sigma * n01(rng);
            o.sigma_rad = sigma;
            const Status s = eif.Update({o});
            if (!s.ok()) {
              std::fprintf(stderr, "run %d step %d: %s\n", run, step,
                           s.message().c_str());
              return 1;
            }
            ++detections;
          } else if (misses) {
            const Status s =
                eif.ApplyMiss(id, [uav, fov](const Eigen::Vector3d& x) {
                  return UavCameraSees(uav, x, fov);
                });
            if (!s.ok()) ++rejected;
          }
        }
        const Eigen::Vector3d e = eif.mean(id) - truth;
        nees.push_back(e.dot(eif.information(id) * e));
      }
      double sum = 0.0;
      for (double v : nees) sum += v;
      std::sort(nees.begin(), nees.end());
      std::printf("| %s | %s | %.2f | %.2f | %.2f | %.1f | %d | %d |\n",
                  mode.name, misses ? "fused" : "ignored", sum / runs,
                  nees[runs / 2], nees[runs * 9 / 10], nees.back(), detections,
                  rejected);
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
}  // namespace splam

int main(int argc, char** argv) { return splam::Main(argc, argv); }
