// Runs a Smoother over a whole Graph, batch or incrementally (pose by pose),
// and reports what it cost. This is the main job's loop (ARCHITECTURE, data
// flow); the CLI only wires flags to it.
#pragma once

#include <functional>
#include <vector>

#include "factors/graph.h"
#include "factors/status.h"
#include "solvers/smoother.h"

namespace splam {

/// When the incremental runner marginalises old poses (thesis 5.9.1,
/// Appendix C).
///   kNone          full smoothing: keep everything. Exact, per-step cost
///   grows. kFixedLag      keep the newest `lag` poses (plus the gauge anchor).
///                  Bounded cost; right for long runs without big loops.
///   kEveryK        every `every` steps marginalise all but the newest pose:
///                  the thesis' scheme; the most linearisation error.
///   kOpportunistic marginalise all but the newest `lag` poses only when the
///                  newest pose is well localised (largest position standard
///                  deviation below `max_position_sigma_m`) or right after a
///                  step that closed a loop; the thesis' own suggestion. Also
///                  caps the active poses at 4 * lag.
enum class MarginalizationPolicy { kNone, kFixedLag, kEveryK, kOpportunistic };

struct MarginalizationOptions {
  MarginalizationPolicy policy = MarginalizationPolicy::kNone;
  int lag = 50;
  int every = 20;
  double max_position_sigma_m = 0.1;
  /// Also marginalise landmarks that no kept pose observes (spelled with a
  /// "+landmarks" suffix, e.g. "lag:50+landmarks"): the state, and so the cost
  /// of a step, stays bounded on a map that keeps growing, at the price of
  /// loop closures through landmarks seen again after the lag (they start
  /// afresh). Without it the prior covers every landmark ever seen.
  bool landmarks = false;
  bool IsValid(std::string* error) const;
};

/// Parses "full", "lag:K", "every:K", "opportunistic" or
/// "opportunistic:SIGMA_M", each but "full" optionally followed by
/// "+landmarks".
Status ParseMarginalizationPolicy(const std::string& spec,
                                  MarginalizationOptions* options);

struct RunOptions {
  SmootherOptions smoother;
  MarginalizationOptions marginalization;
  /// Incremental only: solve the whole problem once at the end, from the
  /// incremental estimate (the "final batch polish").
  bool final_full_solve = true;
  /// Called after every incremental step (step index from 0, step count).
  std::function<void(int, int, const UpdateSummary&)> progress;
  /// Incremental only: data association. When set, each step first adds the
  /// new pose's odometry and composes it (an Update() on the odometry alone),
  /// then hands its landmark edges to this function, which may rewrite their
  /// landmark ids (an id the smoother does not have becomes a new landmark,
  /// initialised from its first observation) or drop edges; then the step's
  /// Update() runs. The step's time includes all of it. Unset, the graph's
  /// landmark ids are the association (known association).
  /// SmootherAssociator::Associate (solvers/smoother_association.h) fits.
  std::function<Status(PoseId, Smoother*, std::vector<Edge>*)> associate;
};

struct RunSummary {
  int poses = 0;
  int landmarks = 0;
  int factors = 0;
  int components = 0;       ///< connected components (one gauge each).
  double initial_cost = 0;  ///< cost of the graph's initial guess.
  double final_cost = 0;    ///< cost of the final estimate.
  int iterations = 0;       ///< LM iterations, summed over every solve.
  double seconds = 0;       ///< wall time of the solve(s), not of I/O.
  bool converged = false;   ///< the last full solve met a tolerance.
  std::string message;      ///< the last full solve's termination message.
  // Incremental only.
  int steps = 0;
  int composed_steps = 0;
  int window_steps = 0;
  int full_steps = 0;
  int marginalised_poses = 0;
  int marginalisations = 0;        ///< Marginalize() calls.
  int marginalised_landmarks = 0;  ///< landmarks out of the state at the end.
  int restarted_landmarks = 0;     ///< seen again after marginalisation.
  int dropped_edges = 0;           ///< edges to already-marginalised poses.
  double max_step_ms = 0;
  double p50_step_ms = 0;
  double p99_step_ms = 0;
  double final_solve_seconds = 0;
  double cost_before_final_solve = 0;
  std::vector<double> step_ms;  ///< per step, in order.
};

/// Applies the marginalisation policy `m` after incremental step k (0-based)
/// whose Update() returned `u`: removes the poses the policy says to (never
/// the gauge anchor) and counts them in summary->marginalised_poses and
/// summary->marginalisations. Used by RunIncremental and by any loop that
/// feeds a Smoother itself (planning/active_estimator.h).
Status ApplyMarginalizationPolicy(const MarginalizationOptions& m, int k,
                                  const UpdateSummary& u, Smoother* smoother,
                                  RunSummary* summary);

/// Adds every pose, landmark and edge of `graph` to `smoother` (which must be
/// empty), with the graph's initial values, and fixes one gauge per connected
/// component that has no prior. Poses without an initial value are an error
/// (complete them first, e.g. with datasets' CompleteInitialGuess).
Status LoadGraph(const Graph& graph, Smoother* smoother, int* components);

/// Batch: load everything, one full solve.
Status RunBatch(const Graph& graph, const RunOptions& options,
                Smoother* smoother, RunSummary* summary);

/// Incremental: one step per pose, in the graph's pose order; a step adds the
/// pose and every edge whose latest pose it is, then calls Update(). Landmark
/// initial values come from their first observation; new poses are composed
/// from the current estimate through their odometry edge.
Status RunIncremental(const Graph& graph, const RunOptions& options,
                      Smoother* smoother, RunSummary* summary);

}  // namespace splam
