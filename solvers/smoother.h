// Smoother: a Ceres factor-graph smoother over SE(2) poses and point / line
// landmarks, addressed by id (ARCHITECTURE rule 3).
//
// Usage:
//   splam::Smoother smoother;
//   smoother.AddPose(0, Eigen::Vector3d::Zero());
//   smoother.AddPose(1, guess);
//   smoother.AddRelativePose(0, 1, T_01, information);
//   smoother.Update();                // incremental, or Solve() for batch
//   Eigen::Vector3d T_w_1 = smoother.Pose(1);
//
// Gauge (STYLE rule 12): SE(2) pose graphs are invariant to a global rigid
// motion. Unless the caller adds a pose prior or calls SetPoseConstant, the
// first pose added is held constant, which fixes the gauge without changing
// the optimum's shape. A graph with several disconnected components needs one
// constant pose (or prior) per component: SetPoseConstant.
//
// Incremental processing (Update) picks the cheapest step that keeps the
// estimate useful:
//   1. nothing but odometry extending the trajectory to new poses: the new
//      poses are composed; the previous optimum stays the optimum (exact);
//   2. otherwise a window solve: the last `window_poses` poses, everything
//      the new factors touch and the landmarks those poses observe are
//      optimised with every factor that touches them; everything else is held
//      constant at its estimate;
//   3. the window is accepted if (a) its cost rose by no more than the
//      chi-square bound of the new residuals and (b) freeing the variables
//      held fixed at its boundary would lower the cost by at most
//      `boundary_decrease_tolerance` (one Gauss-Newton step on each boundary
//      variable predicts 1/2 g^T H^-1 g). Otherwise the step is rolled back
//      and retried on a window grown by graph distance (window_poses hops,
//      then x window_growth), so both ends of a loop bend, up to a full solve.
// Test (b) is what keeps each step near the optimum: a window that absorbs a
// loop closure by bending against its fixed boundary leaves large forces on
// that boundary. The boundary decreases accepted since the last full solve
// are also summed: past `drift_tolerance` the next step that is not pure
// odometry is a full solve (or this one, with defer_drift_solve off), so
// small per-step forces cannot pile up unseen.
// Solve() solves the whole problem (RunIncremental ends with it unless
// RunOptions::final_full_solve is off).
// Every solve re-uses the same cost functions: nothing is copied per step.
// The small problems of Update() (windows, and full solves of a short
// fixed-lag state) run a builtin Levenberg-Marquardt that follows Ceres'
// rules step for step on dense normal equations (see
// SmootherOptions::incremental_solver); the rest go to ceres::Solve.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "factors/gaussian_prior_factor.h"
#include "factors/graph.h"
#include "factors/manifold.h"
#include "factors/robust_loss.h"
#include "factors/status.h"

namespace splam {

/// Marginal covariance back-ends.
///   kCholmodColumns  one CHOLMOD factorisation of J^T J, column solves for
///                    the requested blocks only (default; fastest).
///   kCeresSparseQr   ceres::Covariance with SPARSE_QR.
///   kCeresDenseSvd   ceres::Covariance with DENSE_SVD (small problems only;
///                    reports rank deficiency most reliably).
enum class CovarianceBackend {
  kCholmodColumns,
  kCeresSparseQr,
  kCeresDenseSvd
};

/// Factor families, for per-family robust losses and reporting. A relative
/// pose between poses adjacent in insertion order is odometry, any other is a
/// loop closure; marginalisation priors belong to no family (never robust).
enum class FactorFamily { kOdometry, kLoop, kLandmark, kPrior };
constexpr int kNumFactorFamilies = 4;
/// "odom", "loop", "landmark", "prior".
const char* FactorFamilyName(FactorFamily family);

struct SmootherOptions {
  // Full (batch) solves.
  int max_iterations = 100;
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  int num_threads = 1;
  /// Levenberg-Marquardt's first trust region. Large = start as Gauss-Newton:
  /// from odometry, pose graphs converge in 8 iterations on manhattan instead
  /// of 29 with Ceres' default 1e4; LM still shrinks it when a step fails.
  double initial_trust_region_radius = 1e8;

  // Incremental (Update) window solves.
  int window_poses = 15;           ///< recent poses re-optimised per step.
  int window_max_iterations = 10;  ///< LM iterations per window solve.
  /// Relative cost-change tolerance of the solves inside Update(): a step's
  /// estimate only needs to be good enough for association and planning; the
  /// final Solve() uses function_tolerance.
  double incremental_function_tolerance = 1e-6;
  /// When a window cannot absorb a step, retry (rolled back first) with the
  /// window grown by graph distance: window_poses, then x window_growth each
  /// time, up to the full problem.
  int window_growth = 8;
  /// A window is accepted only if freeing its fixed boundary would lower the
  /// cost by at most this much (1/2 g^T H^-1 g over the boundary variables).
  double boundary_decrease_tolerance = 0.2;
  /// Drift budget: the boundary decreases of the windows accepted since the
  /// last full solve are summed, and once the sum passes this the step is a
  /// full solve (0: never). Each window's test measures one boundary
  /// variable at a time, against all its factors, so a long fixed chain that
  /// would move as a whole (the old path under a map the windows keep
  /// refining) looks stiff at every step while the error accumulates: in the
  /// active-SLAM loop (dense poses, features in view for ~60 steps) the
  /// final-state NEES per dimension was 1.15 with no budget against 1.06
  /// when every step is a full solve (100 trials).
  double drift_tolerance = 1.0;
  /// When a window passes its own tests but takes the drift sum past
  /// drift_tolerance: true = accept it and make the next Update() (that is
  /// not pure odometry) a full solve instead of a window; false = solve the
  /// full problem in this step, from the window's result. Deferring costs one
  /// step of the (bounded, already-tested) drift and saves a window solve on
  /// every drift step: the full solve is then the step's only solve, which
  /// is what keeps these steps, the slowest regular ones, near the median
  /// (benchmarks/latency_driver). Solve() clears a pending one.
  bool defer_drift_solve = true;
  /// Full solve when the window cost rises by more than this chi-square
  /// quantile of the new residual dimensions (2 * delta cost > chi2(p, m)).
  double full_solve_chi2_probability = 0.9999;
  /// Compose new poses from the current estimate through their odometry
  /// edge (a better warm start than a stale initial guess).
  bool compose_new_poses = true;
  /// Window solves: the observations of a free landmark made from poses the
  /// window holds constant (a landmark in the window brings every
  /// observation of it by the active poses) go to Ceres as one residual
  /// block per landmark. Same residuals, same landmark Jacobians, so the same
  /// solve up to rounding, without Ceres' per-block cost (about 2 us a block;
  /// the slowest windows had ~180 blocks, about half of them these).
  /// Factors with a robust loss stay separate.
  bool group_fixed_pose_observations = true;
  /// Window solves: at most this many of the landmarks the window's poses
  /// observe are freed, besides those the step's new factors touch (0: all).
  /// The others, those with the most factors, are held on the window's
  /// boundary. It bounds a window's work, which otherwise grows with the
  /// landmarks in view (benchmarks/latency_driver, README "Bounded cost").
  int max_window_landmarks = 0;
  /// How Update() solves. kBuiltinLevenbergMarquardt: window solves and the
  /// full solves inside Update() with at most builtin_solver_max_tangent free
  /// dimensions run Levenberg-Marquardt by Ceres 2.1's own rules (Jacobi
  /// scaling, LM diagonal, step acceptance and radius update, the three
  /// tolerances, the iteration count) on dense normal equations assembled
  /// block by block from the factors (a marginalisation prior adds its
  /// information directly); larger problems, and Solve(), go to Ceres. It
  /// saves Ceres' per-solve set-up (problem, preprocessing, sparse analysis),
  /// which is most of the time of a small window. Dense Cholesky costs n^3/3,
  /// so above ~120 dimensions Ceres' sparse solver is faster (a 193-dimension
  /// lag-50 full solve: 0.82 ms dense against 0.67 ms in Ceres).
  /// kCeres: every solve through ceres::Solve.
  enum class IncrementalSolver { kCeres, kBuiltinLevenbergMarquardt };
  IncrementalSolver incremental_solver =
      IncrementalSolver::kBuiltinLevenbergMarquardt;
  int builtin_solver_max_tangent = 120;

  /// Robust loss per factor family (index: FactorFamily), applied in every
  /// solve, in Cost() and in marginalisation. Default: least squares.
  std::array<LossSpec, kNumFactorFamilies> losses{};

  bool IsValid(std::string* error) const;
};

/// Parses "loop=cauchy:1,odom=huber:2" (families odom, loop, landmark,
/// prior; losses as ParseLossSpec) into `options->losses`; families not named
/// keep their loss. Errors name the offending item.
Status ParseFamilyLosses(const std::string& text, SmootherOptions* options);

struct SolveSummary {
  bool usable = false;     ///< the solver returned a usable estimate.
  bool converged = false;  ///< a convergence tolerance was met.
  std::string message;     ///< Ceres' termination message.
  double initial_cost =
      0.0;  ///< 1/2 sum ||whitened r||^2 of the solved problem.
  double final_cost = 0.0;
  int iterations = 0;
  double seconds = 0.0;
  int residual_blocks = 0;  ///< factors in the solved (reduced) problem.
  int tangent_size = 0;     ///< free tangent dimensions solved for.
  bool builtin = false;     ///< solved by the builtin LM, not ceres::Solve.
};

struct UpdateSummary {
  enum class Kind { kNothing, kComposed, kWindow, kFull };
  Kind kind = Kind::kNothing;
  int new_factors = 0;
  int window_poses = 0;   ///< free poses in the accepted window solve.
  int escalations = 0;    ///< windows rejected (grown) before acceptance.
  double cost_rise = 0;   ///< cost rise of the last window tried.
  double rise_bound = 0;  ///< its chi-square bound.
  double boundary_decrease = 0;  ///< predicted gain of freeing its boundary.
  /// A full solve because the drift budget ran out (the window itself
  /// passed, in this step or, with defer_drift_solve, in the previous one).
  bool drift_solve = false;
  SolveSummary window;  ///< valid for kWindow and kFull.
  SolveSummary full;    ///< valid for kFull.
  double milliseconds = 0.0;
};

const char* UpdateKindName(UpdateSummary::Kind kind);

/// A relative-pose or landmark factor's standing at the current estimate:
/// its squared whitened residual and the weight its robust loss gives it
/// (rho'(s), 1 for least squares). A loop closure or an observation with
/// weight near 0 has been rejected.
struct FactorWeight {
  PoseId a = 0;   ///< the (first) pose.
  int64_t b = 0;  ///< the second pose, or the landmark.
  FactorFamily family = FactorFamily::kOdometry;
  double chi2 = 0.0;
  double weight = 1.0;
};

/// What Smoother::Marginalize does with landmarks that only the removed poses
/// observe.
enum class LandmarkMarginalization {
  kKeep,               ///< keep every landmark (the prior grows with the map).
  kMarginaliseUnseen,  ///< remove them with the poses (bounded state).
};

/// What stays readable of a marginalised pose.
struct PoseHistory {
  Eigen::Vector3d T_w_at_removal = Eigen::Vector3d::Zero();
  std::vector<LandmarkId> observed_landmarks;
};

/// "builtin" or "ceres" (SmootherOptions::incremental_solver).
Status ParseIncrementalSolver(const std::string& name,
                              SmootherOptions* options);

class Smoother {
 public:
  explicit Smoother(SmootherOptions options = SmootherOptions());
  ~Smoother();
  Smoother(const Smoother&) = delete;
  Smoother& operator=(const Smoother&) = delete;

  /// Adds a pose with its initial guess. Errors: duplicate id, NaN/Inf.
  Status AddPose(PoseId id, const Eigen::Vector3d& T_w_initial);
  /// Adds a landmark. With `initial == nullptr` it is initialised from its
  /// first observation (using that pose's current estimate) at the next
  /// Update() or Solve(). Errors: duplicate id (unless that landmark was
  /// marginalised: then it starts afresh, see Marginalize; its kind must not
  /// change), NaN/Inf.
  Status AddLandmark(LandmarkId id, LandmarkKind kind,
                     const Eigen::Vector2d* initial = nullptr);

  /// Factors. Information matrices must be finite, symmetric, positive
  /// definite; ids must exist. A rejected factor leaves the estimate as is.
  Status AddRelativePose(PoseId a, PoseId b, const Eigen::Vector3d& T_ab,
                         const Eigen::Matrix3d& information);
  Status AddPosePrior(PoseId a, const Eigen::Vector3d& T_w_a,
                      const Eigen::Matrix3d& information);
  Status AddPointObservation(PoseId a, LandmarkId l, const Eigen::Vector2d& p_a,
                             const Eigen::Matrix2d& information);
  Status AddRangeBearing(PoseId a, LandmarkId l, double range_m,
                         double bearing_rad,
                         const Eigen::Matrix2d& information);
  Status AddBearing(PoseId a, LandmarkId l, double bearing_rad,
                    double information);
  Status AddLineObservation(PoseId a, LandmarkId l,
                            const Eigen::Vector2d& line_a,
                            const Eigen::Matrix2d& information);
  /// Adds any Graph edge (dispatches on edge.kind).
  Status AddEdge(const Edge& edge);

  /// Removes poses (thesis Appendix C): every factor touching them is
  /// linearised at the current estimate, the Schur complement onto their
  /// Markov blanket becomes one dense GaussianPriorFactor (square-root
  /// information, linearisation point fixed). Call after Update()/Solve().
  /// Errors: unknown or already marginalised ids, the gauge anchor, every
  /// remaining pose, poses their factors do not determine. On error nothing
  /// changes. Removed poses stay readable: Pose(id) is the estimate at
  /// removal, History(id) also lists the landmarks they observed.
  ///
  /// With `landmarks == kMarginaliseUnseen`, landmarks that no remaining pose
  /// observes (every factor of theirs is the old prior or reaches a removed
  /// pose) are removed in the same Schur complement, so that the prior covers
  /// only what the kept poses see and the cost of a step stays bounded however
  /// large the map grows (a fixed-lag smoother over poses and landmarks). A
  /// removed landmark keeps its estimate at removal; AddLandmark on its id
  /// starts it afresh (no correlation with the old one kept: the smoother then
  /// does not close that loop, which loses information but never double
  /// counts it). If the poses and those landmarks together are not
  /// determined, only the poses are removed.
  Status Marginalize(
      const std::vector<PoseId>& poses,
      LandmarkMarginalization landmarks = LandmarkMarginalization::kKeep);
  bool IsMarginalised(PoseId id) const;
  /// True for a landmark removed by Marginalize (and not added again since);
  /// false for a merged one (MergedInto).
  bool IsLandmarkMarginalised(LandmarkId id) const;

  /// Merges landmark `from` into `into`, two estimates of one landmark (a
  /// line mapped twice): every factor of `from` is moved to `into`, exactly
  /// as if its observations had been associated with `into` in the first
  /// place, and `from` leaves the problem. `into_start` (optional) is the
  /// new starting value of `into` (e.g. the two estimates fused), so that a
  /// robust loss does not reject the moved observations at the first solve.
  /// Call after Update()/Solve(); the next Update() solves with the moved
  /// factors. Afterwards Landmark(from) reads as Landmark(into), from is
  /// neither active nor marginalised, new factors cannot reach it and
  /// MarginalCovariance refuses it (ask for the survivor). A pose
  /// marginalised earlier keeps `from` in its History.
  /// Errors (nothing changes): unknown, equal or already merged or
  /// marginalised ids, different kinds, an uninitialised landmark, a
  /// marginalisation prior on `from`, factors not yet in the solve, a
  /// non-finite start.
  Status MergeLandmark(LandmarkId from, LandmarkId into,
                       const Eigen::Vector2d* into_start = nullptr);
  /// The landmark `id` was finally merged into, following merges of the
  /// survivor too (-1: not merged).
  LandmarkId MergedInto(LandmarkId id) const;
  /// Landmarks of `kind` in the problem (added, initialised, not
  /// marginalised), in increasing id order: the candidates of an association.
  std::vector<LandmarkId> ActiveLandmarks(LandmarkKind kind) const;
  bool History(PoseId id, PoseHistory* history) const;
  /// Poses still in the problem, oldest first.
  std::vector<PoseId> ActivePoses() const;

  /// Holds a pose constant (gauge of an extra connected component).
  Status SetPoseConstant(PoseId id);

  /// Full solve of everything added so far.
  SolveSummary Solve();
  /// Incremental step (see the file comment).
  UpdateSummary Update();

  bool HasPose(PoseId id) const;
  bool HasLandmark(LandmarkId id) const;
  /// True for a pose held constant (the gauge anchor).
  bool IsConstant(PoseId id) const;
  /// Estimate of a pose / landmark. CHECK-fails on an unknown id (use
  /// HasPose / HasLandmark first): an unknown id here is a programming error.
  Eigen::Vector3d Pose(PoseId id) const;
  Eigen::Vector2d Landmark(LandmarkId id) const;
  Estimate GetEstimate() const;

  /// 1/2 sum rho(||whitened r||^2) over every factor at the current
  /// estimate (rho: the factor family's loss; rho(s) = s by default), the
  /// quantity every solve minimises.
  double Cost() const;
  /// FactorWeight of every live relative-pose factor of `family`, in the
  /// order they were added.
  std::vector<FactorWeight> RelativePoseWeights(FactorFamily family) const;
  /// FactorWeight of every live landmark observation (a: the pose, b: the
  /// landmark), in the order they were added.
  std::vector<FactorWeight> LandmarkWeights() const;

  /// Joint marginal covariance of the given poses and landmarks, in that
  /// order (3 rows per pose, 2 per landmark), over the whole problem
  /// (marginalisation priors included). Constant poses have zero covariance.
  /// Errors: unknown ids, rank deficiency (gauge not fixed).
  Status MarginalCovariance(
      const std::vector<PoseId>& poses,
      const std::vector<LandmarkId>& landmarks, Eigen::MatrixXd* covariance,
      CovarianceBackend backend = CovarianceBackend::kCholmodColumns);

  int num_poses() const { return static_cast<int>(pose_order_.size()); }
  int num_active_poses() const { return num_poses() - num_marginalised_; }
  /// Every landmark ever added (marginalised ones included).
  int num_landmarks() const { return static_cast<int>(landmarks_.size()); }
  int num_marginalised_landmarks() const { return num_marginalised_landmarks_; }
  /// AddLandmark calls that started a marginalised landmark afresh.
  int num_restarted_landmarks() const { return num_restarted_landmarks_; }
  /// Live factors (marginalised ones are gone, their priors count).
  int num_factors() const {
    return static_cast<int>(factors_.size()) - num_removed_factors_;
  }
  int num_full_solves() const { return num_full_solves_; }
  const SmootherOptions& options() const { return options_; }

 private:
  struct Variable;
  struct Factor;

  std::vector<FactorWeight> Weights(
      const std::function<bool(const Factor&)>& wanted) const;
  Variable* FindPose(PoseId id) const;
  Variable* FindLandmark(LandmarkId id) const;
  Status AddFactor(std::unique_ptr<ceres::CostFunction> cost,
                   std::vector<Variable*> variables, EdgeKind kind,
                   FactorFamily family, int dim,
                   const Eigen::Vector3d& measurement, bool robust = true);
  /// Adds f's residual block to the problem and f to factors_ and to its
  /// variables' factor lists.
  void Register(std::unique_ptr<Factor> f);
  void InitialiseLandmarks();
  void FixGaugeIfNeeded();
  bool TryCompose();
  void ComposeNewPoses();
  SolveSummary SolveFull(bool incremental);
  struct Saved {
    Variable* variable;
    double value[3];
  };
  struct WindowResult {
    bool covers_all = false;  ///< the window would hold every pose: not solved.
    bool exhausted = false;   ///< the growth reached everything reachable.
    int free_poses = 0;
    double old_cost_before = 0.0;
    double boundary_decrease = 0.0;
    std::vector<Saved> saved;  ///< values before the solve, for roll-back.
  };
  SolveSummary SolveWindow(int radius, int max_iterations,
                           WindowResult* result);
  /// A factor's whitened, loss-weighted residual and Jacobian blocks
  /// (row-major dim x size of each variable), in buffers reused from one
  /// factor to the next (no allocation once they are large enough).
  struct LinearBuffers {
    std::vector<double> residual;
    std::vector<double> jacobian;
    std::vector<double*> blocks;  ///< into `jacobian`, one per variable.
    std::vector<const double*> params;
    std::vector<int> offset;
    Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                   Eigen::RowMajor>>
    Jacobian(size_t i, int rows, int cols) const {
      return {blocks[i], rows, cols};
    }
  };
  bool LineariseInto(const Factor& f, LinearBuffers* buffers) const;
  bool Linearise(const Factor& f, Eigen::VectorXd* residual,
                 std::vector<Eigen::MatrixXd>* jacobians) const;
  double BoundaryDecrease(const std::vector<int>& window_factors,
                          const std::unordered_set<Variable*>& active) const;
  double FactorCost(const Factor& factor) const;
  /// FactorCost in reused buffers (no allocation); NaN if not finite.
  double FactorCostInto(const Factor& factor, LinearBuffers* buffers) const;
  /// IncrementalSolver::kBuiltinLevenbergMarquardt over `factors`, moving
  /// `free` (every other variable they touch is held).
  SolveSummary SolveBuiltin(const std::vector<int>& factors,
                            const std::vector<Variable*>& free,
                            int max_iterations, double function_tolerance);
  /// A marginalisation prior's J^T r = U^T U (x (-) x0) at the current
  /// estimate, and each variable's offset in it. False if not finite.
  bool PriorGradient(const Factor& f, Eigen::VectorXd* gradient,
                     std::vector<int>* offsets) const;
  /// Marginalize's Schur complement and commit: m_vars = the poses (first
  /// num_pose_vars) then the landmarks to remove. `undetermined`: M's
  /// information block is singular (nothing changed).
  Status MarginalizeVariables(const std::vector<Variable*>& m_vars,
                              const std::unordered_set<Variable*>& m_set,
                              size_t num_pose_vars, bool* undetermined);

  SmootherOptions options_;
  Se2Manifold se2_manifold_;
  LineManifold line_manifold_;
  std::unique_ptr<ceres::Problem> problem_;
  std::unordered_map<PoseId, std::unique_ptr<Variable>> poses_;
  std::unordered_map<LandmarkId, std::unique_ptr<Variable>> landmarks_;
  std::vector<Variable*> pose_order_;  ///< every pose ever added, in order.
  std::set<int> active_orders_;  ///< orders of the poses not marginalised.
  std::vector<std::unique_ptr<Factor>> factors_;
  size_t first_new_factor_ = 0;  ///< factors_[first_new_factor_..] are new.
  size_t first_new_pose_ = 0;    ///< pose_order_[first_new_pose_..] are new.
  bool has_prior_ = false;
  bool gauge_fixed_ = false;
  int num_full_solves_ = 0;
  double accepted_drift_ = 0.0;  // sum of accepted windows' boundary decrease
  bool drift_solve_pending_ = false;  // defer_drift_solve: next step is full
  int num_marginalised_ = 0;
  int num_removed_factors_ = 0;
  int num_marginalised_landmarks_ = 0;
  int num_restarted_landmarks_ = 0;
};

}  // namespace splam
