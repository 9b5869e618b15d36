// Outlier loop closures: corrupts manhattan and intel with 1 %, 5 % and 10 %
// false loop closures (seeded; datasets/outliers.h) and solves each with
// least squares, dynamic covariance scaling (`--outlier-rejection dcs`) and a
// Cauchy loss on loop closures. Prints a table of medians over --seeds:
// position RMSE against the clean least-squares optimum, how many false
// closures were rejected (weight rho' < 0.1 at the solution) and how many true
// ones were rejected with them.
//
//   build/benchmarks/outlier_driver [--seeds 5] [--datasets DIR]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "datasets/format.h"
#include "datasets/initial_guess.h"
#include "datasets/outliers.h"
#include "solvers/graph_runner.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct Result {
  double rmse_m = 0;
  double seconds = 0;
  int false_rejected = 0;
  int true_rejected = 0;
  bool converged = false;
};

bool g_incremental = false;

splam::Status Solve(const splam::Graph& graph, const char* loop_loss,
                    splam::Estimate* estimate,
                    std::vector<splam::FactorWeight>* loops,
                    splam::RunSummary* run) {
  splam::RunOptions options;
  if (loop_loss != nullptr) {
    splam::Status s = splam::ParseFamilyLosses(std::string("loop=") + loop_loss,
                                               &options.smoother);
    if (!s.ok()) return s;
  }
  splam::Smoother smoother(options.smoother);
  splam::Status s = g_incremental
                        ? splam::RunIncremental(graph, options, &smoother, run)
                        : splam::RunBatch(graph, options, &smoother, run);
  if (!s.ok()) return s;
  *estimate = smoother.GetEstimate();
  *loops = smoother.RelativePoseWeights(splam::FactorFamily::kLoop);
  return splam::Status::Ok();
}

double PositionRmse(const splam::Estimate& a, const splam::Estimate& b) {
  double sum = 0;
  int n = 0;
  for (const auto& [id, pose] : a.poses) {
    auto it = b.poses.find(id);
    if (it == b.poses.end()) continue;
    sum += (pose.head<2>() - it->second.head<2>()).squaredNorm();
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  int seeds = 5;
  std::string only;
  std::vector<double> fractions = {0.01, 0.05, 0.10};
  // dcs:11.34 = what `splam solve --outlier-rejection dcs` uses (phi = the
  // 99 % chi-square quantile of 3 DOF); dcs:1 is the paper's phi.
  std::vector<const char*> losses = {nullptr, "dcs:11.3449", "dcs:1",
                                     "cauchy:1"};
  std::string dir = std::string(SPLAM_SOURCE_DIR) + "/../shared/datasets";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--seeds") == 0)
      seeds = std::max(1, std::atoi(argv[i + 1]));
    if (std::strcmp(argv[i], "--datasets") == 0) dir = argv[i + 1];
    if (std::strcmp(argv[i], "--mode") == 0)
      g_incremental = std::strcmp(argv[i + 1], "incremental") == 0;
    if (std::strcmp(argv[i], "--only") == 0) only = argv[i + 1];
    if (std::strcmp(argv[i], "--losses") == 0) {
      losses.clear();
      static std::vector<std::string> storage;
      std::string list = argv[i + 1];
      size_t start = 0;
      while (start <= list.size()) {
        size_t comma = list.find(',', start);
        storage.push_back(list.substr(start, comma == std::string::npos
                                                 ? std::string::npos
                                                 : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      for (const std::string& l : storage)
        losses.push_back(l == "none" ? nullptr : l.c_str());
    }
    if (std::strcmp(argv[i], "--fractions") == 0) {
      fractions.clear();
      std::string list = argv[i + 1];
      size_t start = 0;
      while (start <= list.size()) {
        size_t comma = list.find(',', start);
        fractions.push_back(std::atof(
            list.substr(start, comma == std::string::npos ? std::string::npos
                                                          : comma - start)
                .c_str()));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
    }
  }
  const std::pair<const char*, const char*> datasets[] = {
      {"manhattan", "manhattan_g2o/manhattan.g2o"},
      {"intel", "intel_g2o/intel.g2o"}};
  std::printf(
      "| dataset | false closures | loop loss | position RMSE vs clean optimum "
      "m "
      "(median) | worst seed m | false rejected | true rejected | solve s | "
      "converged |\n|---|---:|---|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& [name, relative] : datasets) {
    if (!only.empty() && only != name) continue;
    const std::string path = dir + "/" + relative;
    if (!std::filesystem::exists(path)) {
      std::fprintf(stderr, "skipping %s: %s not found\n", name, path.c_str());
      continue;
    }
    splam::Graph clean;
    splam::Status s = splam::ReadDataset(path, nullptr, &clean);
    if (s.ok()) s = splam::CompleteInitialGuess(&clean, nullptr);
    splam::Estimate reference;
    std::vector<splam::FactorWeight> clean_loops;
    splam::RunSummary run;
    if (s.ok()) s = Solve(clean, nullptr, &reference, &clean_loops, &run);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.message().c_str());
      return 1;
    }
    std::fprintf(stderr, "%s: clean optimum cost %.4f, %zu loop closures\n",
                 name, run.final_cost, clean_loops.size());
    for (double fraction : fractions) {
      for (const char* loss : losses) {
        std::vector<double> rmse, seconds, false_rejected, true_rejected;
        int converged = 0;
        int added_count = 0;
        for (int seed = 1; seed <= seeds; ++seed) {
          splam::Graph graph = clean;
          splam::FalseLoopClosureOptions fo;
          fo.fraction_of_loop_closures = fraction;
          fo.seed = static_cast<uint32_t>(seed);
          std::vector<size_t> added;
          s = splam::AddFalseLoopClosures(fo, &graph, &added);
          if (!s.ok()) {
            std::fprintf(stderr, "%s\n", s.message().c_str());
            return 1;
          }
          added_count = static_cast<int>(added.size());
          std::set<std::pair<splam::PoseId, splam::PoseId>> false_pairs;
          for (size_t i : added) {
            false_pairs.insert({graph.edges[i].pose, graph.edges[i].other});
          }
          splam::Estimate estimate;
          std::vector<splam::FactorWeight> loops;
          const auto t0 = std::chrono::steady_clock::now();
          s = Solve(graph, loss, &estimate, &loops, &run);
          const double secs = std::chrono::duration<double>(
                                  std::chrono::steady_clock::now() - t0)
                                  .count();
          if (!s.ok()) {
            std::fprintf(stderr, "%s\n", s.message().c_str());
            return 1;
          }
          int fr = 0;
          int tr = 0;
          for (const splam::FactorWeight& w : loops) {
            if (w.weight >= 0.1) continue;
            if (false_pairs.count({w.a, w.b}) != 0) {
              ++fr;
            } else {
              ++tr;
            }
          }
          rmse.push_back(PositionRmse(estimate, reference));
          seconds.push_back(secs);
          false_rejected.push_back(fr);
          true_rejected.push_back(tr);
          converged += run.converged ? 1 : 0;
          std::fprintf(stderr, "  %s %.0f%% %s seed %d: rmse %.4f m, %.2f s\n",
                       name, 100 * fraction, loss == nullptr ? "none" : loss,
                       seed, rmse.back(), secs);
        }
        const bool robust = loss != nullptr;
        std::printf(
            "| %s | %.0f %% (%d) | %s | %.4f | %.4f | %s | %s | %.2f | %d/%d "
            "|\n",
            name, 100 * fraction, added_count,
            robust ? loss : "none (least squares)", Median(rmse),
            *std::max_element(rmse.begin(), rmse.end()),
            robust ? std::to_string(static_cast<int>(Median(false_rejected)))
                         .c_str()
                   : "-",
            robust ? std::to_string(static_cast<int>(Median(true_rejected)))
                         .c_str()
                   : "-",
            Median(seconds), converged, seeds);
        std::fflush(stdout);
      }
    }
  }
  return 0;
}
