// Joint marginal covariance of {current pose, every landmark} at the end of
// victoria_park, with each back-end; prints a table of medians.
//
//   build/benchmarks/covariance_driver [--runs 5] [--input FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "datasets/format.h"
#include "datasets/initial_guess.h"
#include "solvers/graph_runner.h"

int main(int argc, char** argv) {
  int runs = 5;
  std::string input = std::string(SPLAM_SOURCE_DIR) +
                      "/datasets/victoria_park/victoria_park.txt";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--runs") == 0)
      runs = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--input") == 0) input = argv[i + 1];
  }
  splam::Graph graph;
  splam::Status s = splam::ReadDataset(input, nullptr, &graph);
  if (s.ok()) s = splam::CompleteInitialGuess(&graph, nullptr);
  splam::Smoother smoother;
  splam::RunSummary run;
  if (s.ok())
    s = splam::RunIncremental(graph, splam::RunOptions(), &smoother, &run);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 1;
  }
  const splam::PoseId current = graph.poses.back().id;
  std::vector<splam::LandmarkId> landmarks;
  for (const auto& [id, p] : smoother.GetEstimate().landmarks)
    landmarks.push_back(id);
  std::printf(
      "%s: %d poses, %zu landmarks, cost %.2f; joint covariance of the "
      "last pose and every landmark (%zu x %zu)\n\n",
      input.c_str(), smoother.num_poses(), landmarks.size(), run.final_cost,
      3 + 2 * landmarks.size(), 3 + 2 * landmarks.size());
  // The back-ends run alternately, CHOLMOD then SPARSE_QR in each round, so
  // that both see the same machine: on a shared 2-core VM the speed of a
  // whole run drifts by up to 1.5x, which moves both medians together. The
  // ratio is the median over rounds of each round's SPARSE_QR / CHOLMOD.
  struct Backend {
    const char* name;
    splam::CovarianceBackend backend;
    std::vector<double> ms;
    Eigen::MatrixXd cov;
  };
  std::vector<Backend> backends = {{"CHOLMOD, requested block ordered last",
                                    splam::CovarianceBackend::kCholmodColumns,
                                    {},
                                    {}},
                                   {"ceres::Covariance SPARSE_QR",
                                    splam::CovarianceBackend::kCeresSparseQr,
                                    {},
                                    {}}};
  std::vector<double> ratios;
  for (int r = 0; r < runs; ++r) {
    for (Backend& b : backends) {
      const auto t0 = std::chrono::steady_clock::now();
      s = smoother.MarginalCovariance({current}, landmarks, &b.cov, b.backend);
      b.ms.push_back(std::chrono::duration<double, std::milli>(
                         std::chrono::steady_clock::now() - t0)
                         .count());
      if (!s.ok()) {
        std::fprintf(stderr, "%s: %s\n", b.name, s.message().c_str());
        return 1;
      }
    }
    ratios.push_back(backends[1].ms.back() / backends[0].ms.back());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf(
      "| back-end | median ms | min ms | max abs diff vs CHOLMOD "
      "|\n|---|---:|---:|---:|\n");
  for (const Backend& b : backends) {
    std::printf("| %s | %.1f | %.1f | %.2e |\n", b.name, median(b.ms),
                *std::min_element(b.ms.begin(), b.ms.end()),
                (b.cov - backends[0].cov).cwiseAbs().maxCoeff());
  }
  std::printf(
      "\nSPARSE_QR / CHOLMOD, median over %d alternating rounds: %.2fx "
      "(min %.2fx, max %.2fx)\n",
      runs, median(ratios), *std::min_element(ratios.begin(), ratios.end()),
      *std::max_element(ratios.begin(), ratios.end()));
  return 0;
}
