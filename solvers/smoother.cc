#include "solvers/smoother.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <unordered_set>
#include <utility>

#include "factors/bearing_factor.h"
#include "factors/chi_square.h"
#include "factors/line_factor.h"
#include "factors/noise.h"
#include "factors/point_factor.h"
#include "factors/pose_prior_factor.h"
#include "factors/range_bearing_factor.h"
#include "factors/relative_pose_factor.h"
#include "solvers/cholmod_covariance.h"

namespace splam {

struct Smoother::Variable {
  enum class Type { kPose, kPoint, kLine };
  Type type = Type::kPose;
  int64_t id = 0;
  double value[3] = {0.0, 0.0, 0.0};
  bool initialised = true;
  bool constant = false;
  int order = -1;             ///< index in pose_order_ (poses only).
  bool composed = false;      ///< warm-started by composition (poses only).
  bool marginalised = false;  ///< removed; `value` is the estimate at removal.
  int64_t merged_into = -1;   ///< MergeLandmark: the landmark it became.
  std::vector<int> factors;   ///< indices into factors_ (live factors only).
  std::vector<LandmarkId> observed;  ///< filled at marginalisation (history).
  /// Scratch for MarginalCovariance: the first column of this variable in
  /// the information matrix, -1 for none. A hash map from variable to column
  /// cost 3.5 ms per 21k lookups on victoria_park (cache misses).
  int column = -1;
  int size() const { return type == Type::kPose ? 3 : 2; }
};

struct Smoother::Factor {
  std::unique_ptr<ceres::CostFunction> cost;
  LossSpec loss_spec;                         ///< kNone: least squares.
  std::unique_ptr<ceres::LossFunction> loss;  ///< nullptr for kNone.
  std::vector<Variable*> variables;
  EdgeKind kind = EdgeKind::kRelativePose;
  FactorFamily family = FactorFamily::kOdometry;
  int dim = 0;
  Eigen::Vector3d measurement = Eigen::Vector3d::Zero();  ///< first dim used.
  ceres::ResidualBlockId block = nullptr;                 ///< in problem_.
  bool marginal_prior = false;  ///< a GaussianPriorFactor from Marginalize.
  /// Marginalisation priors: U^T U, kept so that the next Marginalize adds
  /// the prior as information (O(n^2)) instead of forming J^T J (O(n^3)).
  Eigen::MatrixXd prior_information;
};

namespace {

// Several observations of one landmark from poses that stay constant during
// a solve, as one residual block whose only parameter block is the landmark:
// the stacked residuals of the original factors and their landmark
// Jacobians (the pose Jacobians are not needed, the poses do not move).
class FixedPoseObservations final : public ceres::CostFunction {
 public:
  explicit FixedPoseObservations(int landmark_size) {
    mutable_parameter_block_sizes()->push_back(landmark_size);
    set_num_residuals(0);
  }
  /// `landmark_index`: the landmark's position in the factor's blocks (the
  /// other block is the pose, whose value `pose` must outlive the solve).
  void Add(const ceres::CostFunction* cost, const double* pose,
           int landmark_index) {
    terms_.push_back({cost, pose, landmark_index, num_residuals()});
    set_num_residuals(num_residuals() + cost->num_residuals());
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int k = parameter_block_sizes()[0];
    for (const Term& t : terms_) {
      const double* params[2];
      params[t.landmark_index] = parameters[0];
      params[1 - t.landmark_index] = t.pose;
      double* jac[2] = {nullptr, nullptr};
      const bool want = jacobians != nullptr && jacobians[0] != nullptr;
      if (want) jac[t.landmark_index] = jacobians[0] + t.row * k;
      if (!t.cost->Evaluate(params, residuals + t.row,
                            jacobians != nullptr ? jac : nullptr)) {
        return false;
      }
    }
    return true;
  }

 private:
  struct Term {
    const ceres::CostFunction* cost;
    const double* pose;
    int landmark_index;
    int row;
  };
  std::vector<Term> terms_;
};

// Window solves up to this many tangent dimensions use dense normal
// equations; Ceres stores the window Jacobian densely then, so J^T J costs
// rows * n^2 and a 200-dimensional window took 39 ms a step (fixed-lag
// latency benchmark) against ~1 ms with the sparse solver.
constexpr int kDenseWindowTangent = 48;

double Milliseconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - since)
      .count();
}

std::string IdText(const char* what, int64_t id) {
  std::ostringstream os;
  os << what << " " << id;
  return os.str();
}

SolveSummary ToSummary(const ceres::Solver::Summary& s) {
  SolveSummary out;
  out.usable = s.IsSolutionUsable();
  out.converged = s.termination_type == ceres::CONVERGENCE;
  out.message = s.message;
  out.initial_cost = s.initial_cost;
  out.final_cost = s.final_cost;
  out.iterations = static_cast<int>(s.iterations.size()) - 1;
  out.seconds = s.total_time_in_seconds;
  out.residual_blocks = s.num_residual_blocks_reduced;
  out.tangent_size = s.num_effective_parameters_reduced;
  return out;
}

}  // namespace

const char* UpdateKindName(UpdateSummary::Kind kind) {
  switch (kind) {
    case UpdateSummary::Kind::kNothing:
      return "nothing";
    case UpdateSummary::Kind::kComposed:
      return "composed";
    case UpdateSummary::Kind::kWindow:
      return "window";
    case UpdateSummary::Kind::kFull:
      return "full";
  }
  return "?";
}

Status ParseIncrementalSolver(const std::string& name,
                              SmootherOptions* options) {
  if (name == "builtin") {
    options->incremental_solver =
        SmootherOptions::IncrementalSolver::kBuiltinLevenbergMarquardt;
  } else if (name == "ceres") {
    options->incremental_solver = SmootherOptions::IncrementalSolver::kCeres;
  } else {
    return Status::Error("incremental solver must be builtin or ceres, got '" +
                         name + "'");
  }
  return Status::Ok();
}

bool SmootherOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (max_iterations < 1) os << "max_iterations must be >= 1; ";
  if (window_poses < 1) os << "window_poses must be >= 1; ";
  if (window_max_iterations < 1) os << "window_max_iterations must be >= 1; ";
  if (max_window_landmarks < 0) os << "max_window_landmarks must be >= 0; ";
  if (builtin_solver_max_tangent < 0)
    os << "builtin_solver_max_tangent must be >= 0; ";
  if (window_growth < 2) os << "window_growth must be >= 2; ";
  if (!(boundary_decrease_tolerance >= 0.0))
    os << "boundary_decrease_tolerance must be >= 0; ";
  if (!(drift_tolerance >= 0.0)) os << "drift_tolerance must be >= 0; ";
  if (!(full_solve_chi2_probability > 0.0 && full_solve_chi2_probability < 1.0))
    os << "full_solve_chi2_probability must be in (0, 1); ";
  if (!(function_tolerance >= 0.0) ||
      !(incremental_function_tolerance >= 0.0) ||
      !(gradient_tolerance >= 0.0) || !(parameter_tolerance >= 0.0))
    os << "tolerances must be >= 0; ";
  if (!(initial_trust_region_radius > 0.0))
    os << "initial_trust_region_radius must be > 0; ";
  if (num_threads < 1) os << "num_threads must be >= 1; ";
  for (const LossSpec& loss : losses) {
    if (!(loss.scale > 0.0) || !std::isfinite(loss.scale))
      os << "loss scales must be finite and > 0; ";
  }
  if (error != nullptr) *error = os.str();
  return os.str().empty();
}

const char* FactorFamilyName(FactorFamily family) {
  switch (family) {
    case FactorFamily::kOdometry:
      return "odom";
    case FactorFamily::kLoop:
      return "loop";
    case FactorFamily::kLandmark:
      return "landmark";
    case FactorFamily::kPrior:
      return "prior";
  }
  return "?";
}

Status ParseFamilyLosses(const std::string& text, SmootherOptions* options) {
  std::array<LossSpec, kNumFactorFamilies> losses = options->losses;
  std::array<bool, kNumFactorFamilies> given{};
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string item = text.substr(
        start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      return Status::Error("loss item '" + item +
                           "': expected FAMILY=LOSS (families odom, loop, "
                           "landmark, prior), e.g. loop=cauchy:1");
    }
    const std::string family = item.substr(0, eq);
    int index = -1;
    for (int i = 0; i < kNumFactorFamilies; ++i) {
      if (family == FactorFamilyName(static_cast<FactorFamily>(i))) index = i;
    }
    if (index < 0) {
      return Status::Error("loss item '" + item + "': unknown family '" +
                           family + "' (expected odom, loop, landmark, prior)");
    }
    if (given[index]) {
      return Status::Error("loss item '" + item + "': family '" + family +
                           "' is given twice");
    }
    given[index] = true;
    Status s = ParseLossSpec(item.substr(eq + 1), &losses[index]);
    if (!s.ok()) return s;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  options->losses = losses;
  return Status::Ok();
}

Smoother::Smoother(SmootherOptions options) : options_(std::move(options)) {
  std::string error;
  CHECK(options_.IsValid(&error)) << "invalid SmootherOptions: " << error;
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = true;  // marginalisation removes blocks
  problem_ = std::make_unique<ceres::Problem>(problem_options);
}

Smoother::~Smoother() = default;

Smoother::Variable* Smoother::FindPose(PoseId id) const {
  auto it = poses_.find(id);
  return it == poses_.end() ? nullptr : it->second.get();
}

Smoother::Variable* Smoother::FindLandmark(LandmarkId id) const {
  auto it = landmarks_.find(id);
  return it == landmarks_.end() ? nullptr : it->second.get();
}

Status Smoother::AddPose(PoseId id, const Eigen::Vector3d& T_w_initial) {
  if (poses_.count(id) != 0) {
    return Status::Error("duplicate " + IdText("pose", id));
  }
  if (!T_w_initial.allFinite()) {
    return Status::Error(IdText("pose", id) + ": initial value is not finite");
  }
  auto v = std::make_unique<Variable>();
  v->type = Variable::Type::kPose;
  v->id = id;
  v->value[0] = T_w_initial(0);
  v->value[1] = T_w_initial(1);
  v->value[2] = WrapAngle(T_w_initial(2));
  v->order = static_cast<int>(pose_order_.size());
  active_orders_.insert(v->order);
  problem_->AddParameterBlock(v->value, 3, &se2_manifold_);
  pose_order_.push_back(v.get());
  poses_.emplace(id, std::move(v));
  return Status::Ok();
}

Status Smoother::AddLandmark(LandmarkId id, LandmarkKind kind,
                             const Eigen::Vector2d* initial) {
  const Variable::Type type = kind == LandmarkKind::kLine
                                  ? Variable::Type::kLine
                                  : Variable::Type::kPoint;
  Variable* old = FindLandmark(id);
  if (old != nullptr && !old->marginalised) {
    return Status::Error("duplicate " + IdText("landmark", id));
  }
  if (old != nullptr && old->merged_into >= 0) {
    return Status::Error(IdText("landmark", id) + " was merged into " +
                         IdText("landmark", old->merged_into) +
                         "; it cannot come back");
  }
  if (old != nullptr && old->type != type) {
    return Status::Error(IdText("landmark", id) +
                         " was marginalised as another kind of landmark; it "
                         "cannot come back as a " +
                         (kind == LandmarkKind::kLine ? "line" : "point"));
  }
  if (initial != nullptr && !initial->allFinite()) {
    return Status::Error(IdText("landmark", id) +
                         ": initial value is not finite");
  }
  if (old != nullptr) {
    // Restart (see Marginalize): a fresh variable, nothing of the old kept.
    ++num_restarted_landmarks_;
    --num_marginalised_landmarks_;
    landmarks_.erase(id);
  }
  auto v = std::make_unique<Variable>();
  v->type = type;
  v->id = id;
  v->initialised = initial != nullptr;
  if (initial != nullptr) {
    v->value[0] = (*initial)(0);
    v->value[1] = (*initial)(1);
  }
  if (v->type == Variable::Type::kLine) {
    v->value[0] = WrapAngle(v->value[0]);
    problem_->AddParameterBlock(v->value, 2, &line_manifold_);
  } else {
    problem_->AddParameterBlock(v->value, 2);
  }
  landmarks_.emplace(id, std::move(v));
  return Status::Ok();
}

Status Smoother::AddFactor(std::unique_ptr<ceres::CostFunction> cost,
                           std::vector<Variable*> variables, EdgeKind kind,
                           FactorFamily family, int dim,
                           const Eigen::Vector3d& measurement, bool robust) {
  for (const Variable* v : variables) {
    if (v->merged_into >= 0) {
      return Status::Error(IdText("landmark", v->id) + " was merged into " +
                           IdText("landmark", v->merged_into) +
                           ": new factors cannot reach it");
    }
    if (v->marginalised) {
      const bool pose = v->type == Variable::Type::kPose;
      return Status::Error(IdText(pose ? "pose" : "landmark", v->id) +
                           " was marginalised: new factors cannot reach it" +
                           (pose ? "" : " (AddLandmark starts it afresh)"));
    }
  }
  auto f = std::make_unique<Factor>();
  f->measurement = measurement;
  f->cost = std::move(cost);
  f->variables = std::move(variables);
  f->kind = kind;
  f->family = family;
  f->dim = dim;
  if (robust) {
    f->loss_spec = options_.losses[static_cast<int>(family)];
    f->loss = MakeLoss(f->loss_spec);
  }
  Register(std::move(f));
  return Status::Ok();
}

void Smoother::Register(std::unique_ptr<Factor> f) {
  std::vector<double*> blocks;
  for (Variable* v : f->variables) blocks.push_back(v->value);
  f->block = problem_->AddResidualBlock(f->cost.get(), f->loss.get(), blocks);
  const int index = static_cast<int>(factors_.size());
  for (Variable* v : f->variables) v->factors.push_back(index);
  factors_.push_back(std::move(f));
}

Status Smoother::AddRelativePose(PoseId a, PoseId b,
                                 const Eigen::Vector3d& T_ab,
                                 const Eigen::Matrix3d& information) {
  Variable* va = FindPose(a);
  Variable* vb = FindPose(b);
  if (va == nullptr || vb == nullptr) {
    return Status::Error("relative pose " + std::to_string(a) + " -> " +
                         std::to_string(b) + ": unknown " +
                         IdText("pose", va == nullptr ? a : b));
  }
  if (a == b)
    return Status::Error("relative pose from " + IdText("pose", a) +
                         " to itself");
  if (!T_ab.allFinite()) {
    return Status::Error("relative pose " + std::to_string(a) + " -> " +
                         std::to_string(b) + ": measurement is not finite");
  }
  Eigen::Matrix3d sqrt_information;
  Status s = SqrtInformationFromInformation<3>(information, &sqrt_information);
  if (!s.ok()) {
    return Status::Error("relative pose " + std::to_string(a) + " -> " +
                         std::to_string(b) + ": " + s.message());
  }
  const bool sequential = std::abs(va->order - vb->order) == 1;
  return AddFactor(RelativePoseFactor::Create(T_ab, sqrt_information), {va, vb},
                   EdgeKind::kRelativePose,
                   sequential ? FactorFamily::kOdometry : FactorFamily::kLoop,
                   3, T_ab);
}

Status Smoother::AddPosePrior(PoseId a, const Eigen::Vector3d& T_w_a,
                              const Eigen::Matrix3d& information) {
  Variable* va = FindPose(a);
  if (va == nullptr)
    return Status::Error("pose prior: unknown " + IdText("pose", a));
  if (!T_w_a.allFinite()) {
    return Status::Error("pose prior on " + IdText("pose", a) + ": not finite");
  }
  Eigen::Matrix3d sqrt_information;
  Status s = SqrtInformationFromInformation<3>(information, &sqrt_information);
  if (!s.ok()) {
    return Status::Error("pose prior on " + IdText("pose", a) + ": " +
                         s.message());
  }
  has_prior_ = true;
  return AddFactor(PosePriorFactor::Create(T_w_a, sqrt_information), {va},
                   EdgeKind::kPosePrior, FactorFamily::kPrior, 3, T_w_a);
}

namespace {
// Shared validation of a landmark observation's ids, kind and information.
template <int N>
Status CheckObservation(const char* what, int64_t pose, int64_t landmark,
                        bool pose_ok, bool landmark_ok, bool kind_ok,
                        bool measurement_finite,
                        const Eigen::Matrix<double, N, N>& information,
                        Eigen::Matrix<double, N, N>* sqrt_information) {
  std::ostringstream prefix;
  prefix << what << " " << pose << " -> " << landmark << ": ";
  if (!pose_ok)
    return Status::Error(prefix.str() + "unknown " + IdText("pose", pose));
  if (!landmark_ok) {
    return Status::Error(prefix.str() + "unknown " +
                         IdText("landmark", landmark));
  }
  if (!kind_ok) {
    return Status::Error(prefix.str() + "landmark is of the wrong kind");
  }
  if (!measurement_finite) {
    return Status::Error(prefix.str() + "measurement is not finite");
  }
  Status s = SqrtInformationFromInformation<N>(information, sqrt_information);
  if (!s.ok()) return Status::Error(prefix.str() + s.message());
  return Status::Ok();
}
}  // namespace

Status Smoother::AddPointObservation(PoseId a, LandmarkId l,
                                     const Eigen::Vector2d& p_a,
                                     const Eigen::Matrix2d& information) {
  Variable* va = FindPose(a);
  Variable* vl = FindLandmark(l);
  Eigen::Matrix2d u;
  Status s = CheckObservation<2>(
      "point observation", a, l, va != nullptr, vl != nullptr,
      vl != nullptr && vl->type == Variable::Type::kPoint, p_a.allFinite(),
      information, &u);
  if (!s.ok()) return s;
  return AddFactor(PointFactor::Create(p_a, u), {va, vl}, EdgeKind::kPoint,
                   FactorFamily::kLandmark, 2,
                   Eigen::Vector3d(p_a(0), p_a(1), 0.0));
}

Status Smoother::AddRangeBearing(PoseId a, LandmarkId l, double range_m,
                                 double bearing_rad,
                                 const Eigen::Matrix2d& information) {
  Variable* va = FindPose(a);
  Variable* vl = FindLandmark(l);
  Eigen::Matrix2d u;
  Status s = CheckObservation<2>(
      "range-bearing", a, l, va != nullptr, vl != nullptr,
      vl != nullptr && vl->type == Variable::Type::kPoint,
      std::isfinite(range_m) && std::isfinite(bearing_rad), information, &u);
  if (!s.ok()) return s;
  return AddFactor(RangeBearingFactor::Create(range_m, bearing_rad, u),
                   {va, vl}, EdgeKind::kRangeBearing, FactorFamily::kLandmark,
                   2, Eigen::Vector3d(range_m, bearing_rad, 0.0));
}

Status Smoother::AddBearing(PoseId a, LandmarkId l, double bearing_rad,
                            double information) {
  Variable* va = FindPose(a);
  Variable* vl = FindLandmark(l);
  Eigen::Matrix<double, 1, 1> info;
  info(0, 0) = information;
  Eigen::Matrix<double, 1, 1> u = Eigen::Matrix<double, 1, 1>::Zero();
  Status s =
      CheckObservation<1>("bearing", a, l, va != nullptr, vl != nullptr,
                          vl != nullptr && vl->type == Variable::Type::kPoint,
                          std::isfinite(bearing_rad), info, &u);
  if (!s.ok()) return s;
  return AddFactor(BearingFactor::Create(bearing_rad, u(0, 0)), {va, vl},
                   EdgeKind::kBearing, FactorFamily::kLandmark, 1,
                   Eigen::Vector3d(bearing_rad, 0.0, 0.0));
}

Status Smoother::AddLineObservation(PoseId a, LandmarkId l,
                                    const Eigen::Vector2d& line_a,
                                    const Eigen::Matrix2d& information) {
  Variable* va = FindPose(a);
  Variable* vl = FindLandmark(l);
  Eigen::Matrix2d u;
  Status s = CheckObservation<2>(
      "line observation", a, l, va != nullptr, vl != nullptr,
      vl != nullptr && vl->type == Variable::Type::kLine, line_a.allFinite(),
      information, &u);
  if (!s.ok()) return s;
  return AddFactor(LineFactor::Create(line_a, u), {va, vl}, EdgeKind::kLine,
                   FactorFamily::kLandmark, 2,
                   Eigen::Vector3d(line_a(0), line_a(1), 0.0));
}

Status Smoother::AddEdge(const Edge& e) {
  switch (e.kind) {
    case EdgeKind::kRelativePose:
      return AddRelativePose(e.pose, e.other, e.measurement, e.information);
    case EdgeKind::kPosePrior:
      return AddPosePrior(e.pose, e.measurement, e.information);
    case EdgeKind::kPoint:
      return AddPointObservation(e.pose, e.other, e.measurement.head<2>(),
                                 e.information.topLeftCorner<2, 2>());
    case EdgeKind::kRangeBearing:
      return AddRangeBearing(e.pose, e.other, e.measurement(0),
                             e.measurement(1),
                             e.information.topLeftCorner<2, 2>());
    case EdgeKind::kBearing:
      return AddBearing(e.pose, e.other, e.measurement(0), e.information(0, 0));
    case EdgeKind::kLine:
      return AddLineObservation(e.pose, e.other, e.measurement.head<2>(),
                                e.information.topLeftCorner<2, 2>());
  }
  return Status::Error("unknown edge kind");
}

Status Smoother::SetPoseConstant(PoseId id) {
  Variable* v = FindPose(id);
  if (v == nullptr)
    return Status::Error("SetPoseConstant: unknown " + IdText("pose", id));
  v->constant = true;
  problem_->SetParameterBlockConstant(v->value);
  gauge_fixed_ = true;
  return Status::Ok();
}

void Smoother::FixGaugeIfNeeded() {
  if (gauge_fixed_ || has_prior_ || pose_order_.empty()) return;
  Variable* first = pose_order_.front();
  first->constant = true;
  problem_->SetParameterBlockConstant(first->value);
  gauge_fixed_ = true;
}

// Landmarks added without an initial value take it from their first
// observation, through the inverse of that observation's model.
void Smoother::InitialiseLandmarks() {
  for (size_t i = first_new_factor_; i < factors_.size(); ++i) {
    Factor& f = *factors_[i];
    if (!IsLandmarkEdge(f.kind)) continue;
    Variable* l = f.variables[1];
    if (l->initialised) continue;
    const Eigen::Vector3d T_w_a(f.variables[0]->value);
    const Eigen::Vector3d& z = f.measurement;
    Eigen::Vector2d value;
    switch (f.kind) {
      case EdgeKind::kPoint:
        value = TransformPoint<double>(T_w_a, z.head<2>());
        break;
      case EdgeKind::kRangeBearing:
        value = RangeBearingToWorld(T_w_a, z(0), z(1));
        break;
      case EdgeKind::kBearing:
        // Depth is unobservable from one bearing: start 1 m along the ray.
        value = RangeBearingToWorld(T_w_a, 1.0, z(0));
        break;
      case EdgeKind::kLine:
        value = LineToWorld<double>(T_w_a, z.head<2>());
        break;
      default:
        continue;
    }
    l->value[0] = value(0);
    l->value[1] = value(1);
    l->initialised = true;
  }
}

bool Smoother::TryCompose() {
  // Every new factor must be odometry from an already-estimated pose to a new
  // pose, with each new pose touched by exactly that one factor. Then the new
  // poses' factors have zero residual at the composed values, and the rest
  // of the problem is unchanged: the previous optimum extended by
  // composition is the new optimum.
  if (first_new_pose_ >= pose_order_.size()) return false;
  const int first_new = static_cast<int>(first_new_pose_);
  std::vector<bool> done(pose_order_.size() - first_new_pose_, false);
  for (size_t i = first_new_pose_; i < pose_order_.size(); ++i) {
    done[i - first_new_pose_] = pose_order_[i]->constant;  // gauge anchors
  }
  std::vector<std::pair<const Factor*, bool>> plan;  // (factor, target is b)
  for (size_t i = first_new_factor_; i < factors_.size(); ++i) {
    const Factor& f = *factors_[i];
    if (f.kind != EdgeKind::kRelativePose) return false;
    const Variable* a = f.variables[0];
    const Variable* b = f.variables[1];
    auto known = [&](const Variable* v) {
      return v->order < first_new || done[v->order - first_new];
    };
    const Variable* target = nullptr;
    if (known(a) && !known(b)) target = b;
    if (known(b) && !known(a)) target = a;
    if (target == nullptr || target->factors.size() != 1 || target->constant) {
      return false;
    }
    done[target->order - first_new] = true;
    plan.emplace_back(&f, target == b);
  }
  for (bool d : done) {
    if (!d) return false;
  }
  for (const auto& [f, target_is_b] : plan) {
    const Eigen::Vector3d T_ab = f->measurement;
    Variable* a = f->variables[0];
    Variable* b = f->variables[1];
    if (target_is_b) {
      const Eigen::Vector3d T_w_b =
          Compose<double>(Eigen::Vector3d(a->value), T_ab);
      std::copy(T_w_b.data(), T_w_b.data() + 3, b->value);
    } else {
      const Eigen::Vector3d T_w_a =
          Compose<double>(Eigen::Vector3d(b->value), Inverse<double>(T_ab));
      std::copy(T_w_a.data(), T_w_a.data() + 3, a->value);
    }
  }
  return true;
}

// Warm start for new poses: compose them from an already-estimated neighbour
// through their first odometry edge.
void Smoother::ComposeNewPoses() {
  const int first_new = static_cast<int>(first_new_pose_);
  for (size_t i = first_new_factor_; i < factors_.size(); ++i) {
    const Factor& f = *factors_[i];
    if (f.kind != EdgeKind::kRelativePose) continue;
    Variable* a = f.variables[0];
    Variable* b = f.variables[1];
    if (b->order >= first_new && !b->composed && a->order < b->order &&
        !b->constant) {
      const Eigen::Vector3d T_w_b =
          Compose<double>(Eigen::Vector3d(a->value), f.measurement);
      std::copy(T_w_b.data(), T_w_b.data() + 3, b->value);
      b->composed = true;
    } else if (a->order >= first_new && !a->composed && b->order < a->order &&
               !a->constant) {
      const Eigen::Vector3d T_w_a = Compose<double>(
          Eigen::Vector3d(b->value), Inverse<double>(f.measurement));
      std::copy(T_w_a.data(), T_w_a.data() + 3, a->value);
      a->composed = true;
    }
  }
}

double Smoother::FactorCost(const Factor& f) const {
  std::vector<const double*> blocks;
  for (const Variable* v : f.variables) blocks.push_back(v->value);
  std::vector<double> r(f.dim);
  f.cost->Evaluate(blocks.data(), r.data(), nullptr);
  double sq = 0.0;
  for (double v : r) sq += v * v;
  if (f.loss == nullptr) return 0.5 * sq;
  double rho[3];
  f.loss->Evaluate(sq, rho);
  return 0.5 * rho[0];
}

std::vector<FactorWeight> Smoother::RelativePoseWeights(
    FactorFamily family) const {
  return Weights([&](const Factor& f) {
    return f.kind == EdgeKind::kRelativePose && f.family == family;
  });
}

std::vector<FactorWeight> Smoother::LandmarkWeights() const {
  return Weights([](const Factor& f) {
    return f.kind != EdgeKind::kRelativePose &&
           f.kind != EdgeKind::kPosePrior && !f.marginal_prior &&
           f.variables.size() == 2;
  });
}

std::vector<FactorWeight> Smoother::Weights(
    const std::function<bool(const Factor&)>& wanted) const {
  std::vector<FactorWeight> weights;
  for (const auto& f : factors_) {
    if (f == nullptr || !wanted(*f)) continue;
    std::vector<const double*> blocks;
    for (const Variable* v : f->variables) blocks.push_back(v->value);
    std::vector<double> r(f->dim);
    f->cost->Evaluate(blocks.data(), r.data(), nullptr);
    FactorWeight w;
    w.a = f->variables[0]->id;
    w.b = f->variables[1]->id;
    w.family = f->family;
    for (double v : r) w.chi2 += v * v;
    if (f->loss != nullptr) {
      double rho[3];
      f->loss->Evaluate(w.chi2, rho);
      w.weight = rho[1];
    }
    weights.push_back(w);
  }
  return weights;
}

double Smoother::Cost() const {
  double cost = 0.0;
  for (const auto& f : factors_) {
    if (f != nullptr) cost += FactorCost(*f);
  }
  return cost;
}

SolveSummary Smoother::SolveFull(bool incremental) {
  FixGaugeIfNeeded();
  if (incremental &&
      options_.incremental_solver ==
          SmootherOptions::IncrementalSolver::kBuiltinLevenbergMarquardt) {
    std::vector<Variable*> free;
    int tangent = 0;
    auto add = [&](Variable* v) {
      if (v->constant || v->marginalised || !v->initialised) return;
      free.push_back(v);
      tangent += v->size();
    };
    // Only what is live: walking every pose ever added would make these
    // solves grow with the run under fixed-lag marginalisation.
    if (3 * num_active_poses() <= options_.builtin_solver_max_tangent) {
      for (int o : active_orders_) add(pose_order_[o]);
      for (auto& [id, v] : landmarks_) add(v.get());
    } else {
      tangent = options_.builtin_solver_max_tangent + 1;
    }
    if (tangent <= options_.builtin_solver_max_tangent) {
      // Deterministic order: poses by time, then landmarks by id.
      std::sort(
          free.begin(), free.end(), [](const Variable* a, const Variable* b) {
            if (a->type == Variable::Type::kPose) {
              return b->type != Variable::Type::kPose || a->order < b->order;
            }
            return b->type != Variable::Type::kPose && a->id < b->id;
          });
      std::vector<int> live;
      for (size_t i = 0; i < factors_.size(); ++i) {
        if (factors_[i] != nullptr) live.push_back(static_cast<int>(i));
      }
      ++num_full_solves_;
      return SolveBuiltin(live, free, options_.max_iterations,
                          options_.incremental_function_tolerance);
    }
  }
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  o.max_num_iterations = options_.max_iterations;
  o.initial_trust_region_radius = options_.initial_trust_region_radius;
  o.function_tolerance = incremental ? options_.incremental_function_tolerance
                                     : options_.function_tolerance;
  o.gradient_tolerance = options_.gradient_tolerance;
  o.parameter_tolerance = options_.parameter_tolerance;
  o.num_threads = options_.num_threads;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(o, problem_.get(), &summary);
  ++num_full_solves_;
  return ToSummary(summary);
}

SolveSummary Smoother::Solve() {
  InitialiseLandmarks();
  accepted_drift_ = 0.0;
  drift_solve_pending_ = false;
  SolveSummary s = SolveFull(/*incremental=*/false);
  first_new_factor_ = factors_.size();
  first_new_pose_ = pose_order_.size();
  return s;
}

SolveSummary Smoother::SolveWindow(int radius, int max_iterations,
                                   WindowResult* result) {
  const int n = static_cast<int>(pose_order_.size());
  // Seeds: the last window_poses poses and everything the new factors touch
  // (a loop closure's old end, a re-observed landmark).
  std::unordered_map<Variable*, int> distance;
  std::vector<Variable*> frontier;
  auto seed = [&](Variable* v) {
    if (distance.emplace(v, 0).second) frontier.push_back(v);
  };
  const int first = std::max(0, std::min(n - options_.window_poses,
                                         static_cast<int>(first_new_pose_)));
  for (int i = first; i < n; ++i) {
    if (!pose_order_[i]->marginalised) seed(pose_order_[i]);
  }
  for (size_t i = first_new_factor_; i < factors_.size(); ++i) {
    for (Variable* v : factors_[i]->variables) seed(v);
  }
  // Grow by graph distance: both ends of a loop bend, not only the recent one.
  for (int d = 1; d <= radius && !frontier.empty(); ++d) {
    std::vector<Variable*> next;
    for (Variable* v : frontier) {
      for (int fi : v->factors) {
        for (Variable* w : factors_[fi]->variables) {
          if (distance.emplace(w, d).second) next.push_back(w);
        }
      }
    }
    frontier.swap(next);
  }
  result->exhausted = frontier.empty();
  std::unordered_set<Variable*> active;
  int active_poses = 0;
  for (const auto& [v, d] : distance) {
    active.insert(v);
    active_poses += v->type == Variable::Type::kPose;
  }
  result->covers_all = active_poses >= num_active_poses();
  if (result->covers_all) return SolveSummary();
  // Landmarks observed from the window's poses move with them, at most
  // max_window_landmarks of them (0: all) besides those the seeds hold. The
  // rest, those with the most factors (the best determined, and the dearest
  // to free: each brings every observation of it by the active poses), stay
  // at their estimate on the window's boundary, where the boundary test and
  // the drift budget still weigh them.
  std::vector<Variable*> poses_in_window;
  for (Variable* v : active) {
    if (v->type == Variable::Type::kPose) poses_in_window.push_back(v);
  }
  std::sort(
      poses_in_window.begin(), poses_in_window.end(),
      [](const Variable* a, const Variable* b) { return a->order < b->order; });
  std::vector<Variable*> moving;
  for (Variable* p : poses_in_window) {
    for (int fi : p->factors) {
      for (Variable* v : factors_[fi]->variables) {
        if (v->type != Variable::Type::kPose && active.insert(v).second) {
          moving.push_back(v);
        }
      }
    }
  }
  const size_t cap = static_cast<size_t>(options_.max_window_landmarks);
  if (cap > 0 && moving.size() > cap) {
    std::stable_sort(moving.begin(), moving.end(),
                     [](const Variable* a, const Variable* b) {
                       return a->factors.size() < b->factors.size();
                     });
    for (size_t i = cap; i < moving.size(); ++i) active.erase(moving[i]);
  }
  int* free_poses = &result->free_poses;
  double* old_cost_before = &result->old_cost_before;
  std::vector<Saved>* saved = &result->saved;
  saved->clear();
  for (Variable* v : active) {
    Saved sv;
    sv.variable = v;
    std::copy(v->value, v->value + 3, sv.value);
    saved->push_back(sv);
  }
  std::unordered_set<int> factor_set;
  for (Variable* v : active) {
    for (int fi : v->factors) factor_set.insert(fi);
  }
  std::vector<int> factor_list(factor_set.begin(), factor_set.end());
  std::sort(factor_list.begin(), factor_list.end());
  *free_poses = 0;
  *old_cost_before = 0.0;
  {
    LinearBuffers cost_buffers;
    for (int fi : factor_list) {
      if (fi < static_cast<int>(first_new_factor_)) {
        *old_cost_before += FactorCostInto(*factors_[fi], &cost_buffers);
      }
    }
  }
  // The free variables, in order of first appearance (deterministic).
  std::vector<Variable*> free_vars;
  int free_tangent = 0;
  {
    std::unordered_set<Variable*> listed;
    for (int fi : factor_list) {
      for (Variable* v : factors_[fi]->variables) {
        if (v->constant || active.count(v) == 0) continue;
        if (!listed.insert(v).second) continue;
        free_vars.push_back(v);
        free_tangent += v->size();
        if (v->type == Variable::Type::kPose) ++*free_poses;
      }
    }
  }
  if (options_.incremental_solver ==
          SmootherOptions::IncrementalSolver::kBuiltinLevenbergMarquardt &&
      free_tangent <= options_.builtin_solver_max_tangent) {
    SolveSummary out = SolveBuiltin(factor_list, free_vars, max_iterations,
                                    options_.incremental_function_tolerance);
    result->boundary_decrease = BoundaryDecrease(factor_list, active);
    return out;
  }
  *free_poses = 0;
  int tangent = 0;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.enable_fast_removal = false;
  ceres::Problem local(po);
  auto add_block = [&](Variable* v) {
    if (local.HasParameterBlock(v->value)) return;
    if (v->type == Variable::Type::kPose) {
      local.AddParameterBlock(v->value, 3, &se2_manifold_);
    } else if (v->type == Variable::Type::kLine) {
      local.AddParameterBlock(v->value, 2, &line_manifold_);
    } else {
      local.AddParameterBlock(v->value, 2);
    }
    if (v->constant || active.count(v) == 0) {
      local.SetParameterBlockConstant(v->value);
    } else {
      tangent += v->size();
      if (v->type == Variable::Type::kPose) ++*free_poses;
    }
  };
  // A pose is fixed in this solve when it is constant or outside the window.
  auto fixed = [&](const Variable* v) {
    return v->constant || active.count(const_cast<Variable*>(v)) == 0;
  };
  // The landmark (index into f.variables) of a plain observation of a free
  // landmark from a fixed pose, or -1.
  auto groupable = [&](const Factor& f) {
    if (!options_.group_fixed_pose_observations || f.loss != nullptr ||
        f.marginal_prior || !IsLandmarkEdge(f.kind) ||
        f.variables.size() != 2) {
      return -1;
    }
    const int l = f.variables[0]->type == Variable::Type::kPose ? 1 : 0;
    if (f.variables[1 - l]->type != Variable::Type::kPose ||
        !fixed(f.variables[1 - l]) || fixed(f.variables[l])) {
      return -1;
    }
    return l;
  };
  std::unordered_map<const Variable*, int> fixed_observations;
  for (int fi : factor_list) {
    const Factor& f = *factors_[fi];
    const int l = groupable(f);
    if (l >= 0) ++fixed_observations[f.variables[l]];
  }
  // Groups in order of their first factor (factor_list is sorted), so the
  // problem is built the same way every time.
  std::vector<std::unique_ptr<FixedPoseObservations>> groups;
  std::vector<Variable*> group_landmarks;
  std::unordered_map<const Variable*, FixedPoseObservations*> group_of;
  for (int fi : factor_list) {
    Factor& f = *factors_[fi];
    const int l = groupable(f);
    if (l >= 0 && fixed_observations[f.variables[l]] >= 2) {
      FixedPoseObservations*& g = group_of[f.variables[l]];
      if (g == nullptr) {
        groups.push_back(
            std::make_unique<FixedPoseObservations>(f.variables[l]->size()));
        g = groups.back().get();
        group_landmarks.push_back(f.variables[l]);
      }
      g->Add(f.cost.get(), f.variables[1 - l]->value, l);
      continue;
    }
    std::vector<double*> blocks;
    for (Variable* v : f.variables) {
      add_block(v);
      blocks.push_back(v->value);
    }
    local.AddResidualBlock(f.cost.get(), f.loss.get(), blocks);
  }
  for (size_t i = 0; i < groups.size(); ++i) {
    add_block(group_landmarks[i]);
    local.AddResidualBlock(groups[i].get(), nullptr, group_landmarks[i]->value);
  }
  ceres::Solver::Options o;
  o.linear_solver_type = tangent <= kDenseWindowTangent
                             ? ceres::DENSE_NORMAL_CHOLESKY
                             : ceres::SPARSE_NORMAL_CHOLESKY;
  o.max_num_iterations = max_iterations;
  o.initial_trust_region_radius = options_.initial_trust_region_radius;
  o.function_tolerance = options_.incremental_function_tolerance;
  o.gradient_tolerance = options_.gradient_tolerance;
  o.parameter_tolerance = options_.parameter_tolerance;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &local, &summary);
  result->boundary_decrease = BoundaryDecrease(factor_list, active);
  return ToSummary(summary);
}

// Residual and Jacobians (dim x variable size, one per variable) of a factor
// at the current values. Every manifold here has an identity Plus Jacobian, so
// ambient and tangent Jacobians coincide.
bool Smoother::Linearise(const Factor& f, Eigen::VectorXd* residual,
                         std::vector<Eigen::MatrixXd>* jacobians) const {
  LinearBuffers b;
  if (!LineariseInto(f, &b)) return false;
  *residual = Eigen::Map<const Eigen::VectorXd>(b.residual.data(), f.dim);
  jacobians->clear();
  for (size_t i = 0; i < f.variables.size(); ++i) {
    jacobians->emplace_back(b.Jacobian(i, f.dim, f.variables[i]->size()));
  }
  return true;
}

bool Smoother::LineariseInto(const Factor& f, LinearBuffers* b) const {
  const size_t nv = f.variables.size();
  b->params.resize(nv);
  b->offset.resize(nv + 1);
  b->offset[0] = 0;
  for (size_t i = 0; i < nv; ++i) {
    b->params[i] = f.variables[i]->value;
    b->offset[i + 1] = b->offset[i] + f.dim * f.variables[i]->size();
  }
  b->residual.resize(f.dim);
  b->jacobian.resize(b->offset[nv]);
  b->blocks.resize(nv);
  for (size_t i = 0; i < nv; ++i)
    b->blocks[i] = b->jacobian.data() + b->offset[i];
  if (!f.cost->Evaluate(b->params.data(), b->residual.data(),
                        b->blocks.data())) {
    return false;
  }
  Eigen::Map<Eigen::VectorXd> r(b->residual.data(), f.dim);
  if (f.loss != nullptr) {
    // Iteratively reweighted least squares: sqrt(rho') scales residual and
    // Jacobians, so the gradient J^T rho' r is exact and the Hessian is
    // rho' J^T J (the curvature term rho'' is dropped, which keeps it PSD).
    // Every loss here has rho'' <= 0, where this is exactly what
    // ceres::Problem::Evaluate's corrector does.
    double rho[3];
    f.loss->Evaluate(r.squaredNorm(), rho);
    const double w = std::sqrt(std::max(rho[1], 0.0));
    r *= w;
    for (double& x : b->jacobian) x *= w;
  }
  return r.allFinite();
}

bool Smoother::PriorGradient(const Factor& f, Eigen::VectorXd* gradient,
                             std::vector<int>* offsets) const {
  const auto& prior = static_cast<const GaussianPriorFactor&>(*f.cost);
  const Eigen::VectorXd& x0 = prior.linearisation_point();
  Eigen::VectorXd delta(x0.size());
  offsets->clear();
  int o = 0;
  for (size_t i = 0; i < f.variables.size(); ++i) {
    const PriorBlock& pb = prior.blocks()[i];
    offsets->push_back(o);
    for (int k = 0; k < pb.size; ++k)
      delta(o + k) = f.variables[i]->value[k] - x0(o + k);
    if (pb.angle_index >= 0)
      delta(o + pb.angle_index) = WrapAngle(delta(o + pb.angle_index));
    o += pb.size;
  }
  if (!delta.allFinite()) return false;
  *gradient = f.prior_information * delta;
  return true;
}

double Smoother::FactorCostInto(const Factor& f, LinearBuffers* b) const {
  const size_t nv = f.variables.size();
  b->params.resize(nv);
  for (size_t i = 0; i < nv; ++i) b->params[i] = f.variables[i]->value;
  b->residual.resize(f.dim);
  if (!f.cost->Evaluate(b->params.data(), b->residual.data(), nullptr)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  double sq = 0.0;
  for (int i = 0; i < f.dim; ++i) sq += b->residual[i] * b->residual[i];
  if (f.loss == nullptr) return 0.5 * sq;
  double rho[3];
  f.loss->Evaluate(sq, rho);
  return 0.5 * rho[0];
}

// Levenberg-Marquardt as Ceres 2.1's TrustRegionMinimizer and
// LevenbergMarquardtStrategy run it with the options SolveWindow gives Ceres
// (Jacobi scaling fixed at iteration 0, LM diagonal diag(J^T J) clamped to
// [1e-6, 1e32] over the radius, min_relative_decrease 1e-3, radius update
// max(1/3, 1 - (2 rho - 1)^3) capped at 1e16, halving with a doubling
// factor after a rejected step, the three tolerances checked where Ceres
// checks them, and Ceres' iteration count), on dense normal equations
// H = sum J^T J assembled from the factors' Jacobian blocks of the free
// variables. The manifolds' Plus moves the variables; every Plus Jacobian is
// the identity, so H is already in tangent space.
SolveSummary Smoother::SolveBuiltin(const std::vector<int>& factors,
                                    const std::vector<Variable*>& free,
                                    int max_iterations,
                                    double function_tolerance) {
  const auto start = std::chrono::steady_clock::now();
  SolveSummary out;
  out.builtin = true;
  // Variable::column is scratch (MarginalCovariance leaves its own there):
  // clear it on everything the factors touch, then number the free ones.
  for (int fi : factors) {
    for (Variable* v : factors_[fi]->variables) v->column = -1;
  }
  int n = 0;
  for (Variable* v : free) {
    v->column = n;
    n += v->size();
  }
  out.tangent_size = n;
  // Factors with a free variable (the reduced program) and the cost of the
  // others, which no step changes (Ceres' fixed_cost).
  LinearBuffers lin;
  std::vector<int> live;
  double fixed_cost = 0.0;
  for (int fi : factors) {
    const Factor& f = *factors_[fi];
    bool moves = false;
    for (const Variable* v : f.variables) moves |= v->column >= 0;
    if (moves) {
      live.push_back(fi);
    } else {
      fixed_cost += FactorCostInto(f, &lin);
    }
  }
  out.residual_blocks = static_cast<int>(live.size());
  auto live_cost = [&]() {
    double c = 0.0;
    for (int fi : live) c += FactorCostInto(*factors_[fi], &lin);
    return c;
  };
  // H = J^T J over the free tangent space, dense.
  Eigen::MatrixXd H(n, n);
  Eigen::VectorXd g(n);
  // H and g = J^T r at the current values; false if a factor fails.
  Eigen::VectorXd prior_g;
  std::vector<int> prior_offsets;
  auto linearise = [&]() {
    H.setZero();
    g.setZero();
    // Adds block(i, j) (rows of va, columns of vb) to H.
    auto add = [&](const Variable* va, const Variable* vb, const auto& block) {
      H.block(va->column, vb->column, va->size(), vb->size()) += block;
    };
    for (int fi : live) {
      const Factor& f = *factors_[fi];
      if (f.marginal_prior && f.prior_information.size() > 0) {
        // Linear in the tangent space: J^T J is the prior's information and
        // J^T r its gradient, so no Jacobian product is formed.
        if (!PriorGradient(f, &prior_g, &prior_offsets)) return false;
        for (size_t ia = 0; ia < f.variables.size(); ++ia) {
          const Variable* va = f.variables[ia];
          if (va->column < 0) continue;
          g.segment(va->column, va->size()) +=
              prior_g.segment(prior_offsets[ia], va->size());
          for (size_t ib = 0; ib < f.variables.size(); ++ib) {
            const Variable* vb = f.variables[ib];
            if (vb->column < 0) continue;
            add(va, vb,
                f.prior_information.block(prior_offsets[ia], prior_offsets[ib],
                                          va->size(), vb->size()));
          }
        }
        continue;
      }
      if (!LineariseInto(f, &lin)) return false;
      const Eigen::Map<const Eigen::VectorXd> r(lin.residual.data(), f.dim);
      for (size_t ia = 0; ia < f.variables.size(); ++ia) {
        const Variable* va = f.variables[ia];
        if (va->column < 0) continue;
        const auto Ja = lin.Jacobian(ia, f.dim, va->size());
        g.segment(va->column, va->size()).noalias() += Ja.transpose() * r;
        for (size_t ib = 0; ib < f.variables.size(); ++ib) {
          const Variable* vb = f.variables[ib];
          if (vb->column < 0) continue;
          const auto Jb = lin.Jacobian(ib, f.dim, vb->size());
          // At most 3 x 3: on the stack, no allocation per pair.
          const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>
              block = Ja.transpose() * Jb;
          add(va, vb, block);
        }
      }
    }
    return g.allFinite() && H.allFinite();
  };
  auto plus = [&](const Variable* v, const double* x, const double* delta,
                  double* y) {
    if (v->type == Variable::Type::kPose) {
      return se2_manifold_.Plus(x, delta, y);
    }
    if (v->type == Variable::Type::kLine) {
      return line_manifold_.Plus(x, delta, y);
    }
    y[0] = x[0] + delta[0];
    y[1] = x[1] + delta[1];
    return true;
  };
  Eigen::VectorXd x(n), candidate(n);
  for (const Variable* v : free)
    std::copy(v->value, v->value + v->size(), x.data() + v->column);
  auto scatter = [&](const Eigen::VectorXd& from) {
    for (Variable* v : free)
      std::copy(from.data() + v->column, from.data() + v->column + v->size(),
                v->value);
  };
  // Plus over every free variable; false if one fails.
  auto plus_all = [&](const Eigen::VectorXd& from, const Eigen::VectorXd& d,
                      Eigen::VectorXd* to) {
    for (const Variable* v : free) {
      if (!plus(v, from.data() + v->column, d.data() + v->column,
                to->data() + v->column)) {
        return false;
      }
    }
    return true;
  };
  double cost = live_cost();
  out.initial_cost = cost + fixed_cost;
  auto finish = [&](bool usable, bool converged, const char* message) {
    scatter(x);
    for (Variable* v : free) v->column = -1;
    out.usable = usable;
    out.converged = converged;
    out.message = message;
    out.final_cost = cost + fixed_cost;
    out.seconds = Milliseconds(start) / 1e3;
    return out;
  };
  if (!std::isfinite(cost) || !linearise()) {
    return finish(false, false, "dense window: initial evaluation failed");
  }
  Eigen::VectorXd scale(n);
  for (int i = 0; i < n; ++i) scale(i) = 1.0 / (1.0 + std::sqrt(H(i, i)));
  auto gradient_max_norm = [&]() {
    Eigen::VectorXd projected(n);
    if (!plus_all(x, -g, &projected)) {
      return std::numeric_limits<double>::infinity();
    }
    return (x - projected).lpNorm<Eigen::Infinity>();
  };
  double radius = options_.initial_trust_region_radius;
  double decrease_factor = 2.0;
  double x_norm = -1.0;    // Ceres leaves it invalid until the first step
  bool successful = true;  // iteration 0 counts as a successful step
  int invalid_steps = 0;
  Eigen::VectorXd step(n);
  for (int iteration = 0;; ++iteration) {
    // Ceres' FinalizeIterationAndCheckIfMinimizerCanContinue.
    out.iterations = iteration;
    if (iteration >= max_iterations) {
      return finish(true, false, "maximum iterations");
    }
    if (successful && gradient_max_norm() <= options_.gradient_tolerance) {
      return finish(true, true, "gradient tolerance");
    }
    if (radius <= 1e-32) return finish(true, true, "minimum radius");
    // The step: (S H S + D / radius) z = -S g, step = S z.
    Eigen::MatrixXd A = scale.asDiagonal() * H * scale.asDiagonal();
    for (int i = 0; i < n; ++i) {
      A(i, i) += std::min(std::max(A(i, i), 1e-6), 1e32) / radius;
    }
    Eigen::LLT<Eigen::MatrixXd> llt(A);
    bool valid = llt.info() == Eigen::Success;
    double model_decrease = 0.0;
    if (valid) step = scale.cwiseProduct(llt.solve(-scale.cwiseProduct(g)));
    if (valid) {
      model_decrease = -(g.dot(step) + 0.5 * step.dot(H * step));
      valid = step.allFinite() && model_decrease > 0.0;
    }
    if (!valid) {  // Ceres: StepIsInvalid = a rejected step, 5 at most
      if (++invalid_steps >= 5) {
        return finish(false, false, "dense window: invalid steps");
      }
      successful = false;
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      continue;
    }
    invalid_steps = 0;
    double candidate_cost = std::numeric_limits<double>::max();
    if (!plus_all(x, step, &candidate)) {
      candidate = x;  // never fails for these manifolds; reject the step
    } else {
      scatter(candidate);
      candidate_cost = live_cost();
      if (!std::isfinite(candidate_cost)) {
        candidate_cost = std::numeric_limits<double>::max();
      }
    }
    if (candidate_cost == std::numeric_limits<double>::max()) {
      successful = false;
      scatter(x);
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      continue;
    }
    if ((x - candidate).norm() <= options_.parameter_tolerance *
                                      (x_norm + options_.parameter_tolerance)) {
      return finish(true, true, "parameter tolerance");
    }
    if (std::abs(cost - candidate_cost) <= function_tolerance * cost) {
      return finish(true, true, "function tolerance");
    }
    const double relative_decrease = (cost - candidate_cost) / model_decrease;
    successful = relative_decrease > 1e-3;
    if (successful) {
      radius = std::min(
          1e16,
          radius / std::max(1.0 / 3.0,
                            1.0 - std::pow(2.0 * relative_decrease - 1.0, 3)));
      decrease_factor = 2.0;
      x = candidate;
      x_norm = x.norm();
      cost = candidate_cost;
      if (!linearise()) {
        out.iterations = iteration + 1;
        return finish(false, false, "dense window: evaluation failed");
      }
    } else {
      scatter(x);
      radius /= decrease_factor;
      decrease_factor *= 2.0;
    }
  }
}

// The cost decrease that freeing the window's boundary would promise: for each
// variable held constant next to the window, one Gauss-Newton step on it alone
// (with every factor it has) predicts 1/2 g^T H^-1 g. A window that absorbed
// new information by bending against its fixed boundary leaves large forces
// there; a window at the optimum leaves (almost) none.
double Smoother::BoundaryDecrease(
    const std::vector<int>& window_factors,
    const std::unordered_set<Variable*>& active) const {
  std::unordered_set<Variable*> boundary;
  for (int fi : window_factors) {
    for (Variable* v : factors_[fi]->variables) {
      if (!v->constant && active.count(v) == 0) boundary.insert(v);
    }
  }
  double decrease = 0.0;
  // A marginalisation prior reaches every boundary variable it covers: its
  // gradient is computed once, and its Hessian block read from U^T U.
  std::unordered_map<int, std::pair<Eigen::VectorXd, std::vector<int>>>
      prior_gradients;
  LinearBuffers lin;
  for (Variable* b : boundary) {
    const int k = b->size();
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int fi : b->factors) {
      const Factor& f = *factors_[fi];
      if (f.marginal_prior && f.prior_information.size() > 0) {
        auto it = prior_gradients.find(fi);
        if (it == prior_gradients.end()) {
          std::pair<Eigen::VectorXd, std::vector<int>> entry;
          if (!PriorGradient(f, &entry.first, &entry.second)) continue;
          it = prior_gradients.emplace(fi, std::move(entry)).first;
        }
        for (size_t i = 0; i < f.variables.size(); ++i) {
          if (f.variables[i] != b) continue;
          const int at = it->second.second[i];
          g.head(k) += it->second.first.segment(at, k);
          h.topLeftCorner(k, k) += f.prior_information.block(at, at, k, k);
        }
        continue;
      }
      if (!LineariseInto(f, &lin)) continue;
      const Eigen::Map<const Eigen::VectorXd> r(lin.residual.data(), f.dim);
      for (size_t i = 0; i < f.variables.size(); ++i) {
        if (f.variables[i] != b) continue;
        const auto j = lin.Jacobian(i, f.dim, k);
        g.head(k) += j.transpose() * r;
        h.topLeftCorner(k, k) += j.transpose() * j;
      }
    }
    // Fixed-size LDLT (no allocation): one per boundary variable per window.
    if (k == 3) {
      const Eigen::Matrix3d hk = h + 1e-9 * Eigen::Matrix3d::Identity();
      decrease += 0.5 * g.dot(hk.ldlt().solve(g));
    } else {
      const Eigen::Matrix2d hk =
          h.topLeftCorner<2, 2>() + 1e-9 * Eigen::Matrix2d::Identity();
      const Eigen::Vector2d g2 = g.head<2>();
      decrease += 0.5 * g2.dot(hk.ldlt().solve(g2));
    }
  }
  return decrease;
}

UpdateSummary Smoother::Update() {
  const auto start = std::chrono::steady_clock::now();
  UpdateSummary out;
  out.new_factors = static_cast<int>(factors_.size() - first_new_factor_);
  if (out.new_factors == 0 && first_new_pose_ == pose_order_.size()) {
    out.milliseconds = Milliseconds(start);
    return out;
  }
  FixGaugeIfNeeded();
  if (TryCompose()) {
    out.kind = UpdateSummary::Kind::kComposed;
  } else {
    if (options_.compose_new_poses) ComposeNewPoses();
    InitialiseLandmarks();
    // Cost of the old factors in the window before the new ones arrived is
    // (close to) the previous window optimum; the rise after the window solve
    // measures how well the window absorbed the new information.
    int new_dim = 0;
    for (size_t i = first_new_factor_; i < factors_.size(); ++i) {
      new_dim += factors_[i]->dim;
    }
    out.rise_bound =
        0.5 * ChiSquareQuantile(options_.full_solve_chi2_probability,
                                std::max(1, new_dim));
    // Escalate: window, window * growth, ... until the rise is explained by
    // the new residuals' chi-square bound, or the window would cover every
    // pose, in which case solve the full problem. Each failed attempt is
    // rolled back so the next one starts from the pre-update state.
    int radius = 0;
    int iterations = options_.window_max_iterations;
    out.kind = UpdateSummary::Kind::kFull;
    out.drift_solve = drift_solve_pending_;
    while (!drift_solve_pending_) {
      WindowResult w;
      out.window = SolveWindow(radius, iterations, &w);
      if (w.covers_all) break;
      out.window_poses = w.free_poses;
      out.cost_rise = out.window.final_cost - w.old_cost_before;
      out.boundary_decrease = w.boundary_decrease;
      if (out.window.usable && out.cost_rise <= out.rise_bound &&
          w.boundary_decrease <= options_.boundary_decrease_tolerance) {
        const double drift = accepted_drift_ + w.boundary_decrease;
        if (options_.drift_tolerance > 0.0 &&
            drift > options_.drift_tolerance) {
          if (options_.defer_drift_solve) {
            drift_solve_pending_ = true;  // the next step is a full solve
          } else {
            out.drift_solve = true;  // keep the window's result as the start
            break;
          }
        }
        accepted_drift_ = drift;
        out.kind = UpdateSummary::Kind::kWindow;
        break;
      }
      for (const Saved& sv : w.saved) {
        std::copy(sv.value, sv.value + 3, sv.variable->value);
      }
      ++out.escalations;
      // A window that already holds everything its seeds can reach (another
      // component is elsewhere) cannot grow: solve the full problem.
      if (w.exhausted || radius > num_poses()) break;
      radius =
          radius == 0 ? options_.window_poses : radius * options_.window_growth;
      iterations = options_.max_iterations;
    }
    if (out.kind == UpdateSummary::Kind::kFull) {
      out.full = SolveFull(/*incremental=*/true);
      out.window_poses = num_active_poses();
      accepted_drift_ = 0.0;
      drift_solve_pending_ = false;
    }
  }
  first_new_factor_ = factors_.size();
  first_new_pose_ = pose_order_.size();
  out.milliseconds = Milliseconds(start);
  return out;
}

bool Smoother::HasPose(PoseId id) const { return poses_.count(id) != 0; }
bool Smoother::IsConstant(PoseId id) const {
  const Variable* v = FindPose(id);
  return v != nullptr && v->constant;
}
bool Smoother::HasLandmark(LandmarkId id) const {
  return landmarks_.count(id) != 0;
}

Eigen::Vector3d Smoother::Pose(PoseId id) const {
  const Variable* v = FindPose(id);
  CHECK(v != nullptr) << "unknown pose id " << id;
  return Eigen::Vector3d(v->value[0], v->value[1], v->value[2]);
}

Eigen::Vector2d Smoother::Landmark(LandmarkId id) const {
  const Variable* v = FindLandmark(id);
  CHECK(v != nullptr) << "unknown landmark id " << id;
  while (v->merged_into >= 0) v = FindLandmark(v->merged_into);
  return Eigen::Vector2d(v->value[0], v->value[1]);
}

Estimate Smoother::GetEstimate() const {
  Estimate e;
  for (const auto& [id, v] : poses_) e.poses[id] = Pose(id);
  for (const auto& [id, v] : landmarks_) e.landmarks[id] = Landmark(id);
  return e;
}

Status Smoother::MarginalCovariance(const std::vector<PoseId>& poses,
                                    const std::vector<LandmarkId>& landmarks,
                                    Eigen::MatrixXd* covariance,
                                    CovarianceBackend backend) {
  std::vector<Variable*> vars;
  for (PoseId id : poses) {
    Variable* v = FindPose(id);
    if (v == nullptr)
      return Status::Error("MarginalCovariance: unknown " + IdText("pose", id));
    if (v->marginalised) {
      return Status::Error("MarginalCovariance: " + IdText("pose", id) +
                           " was marginalised");
    }
    vars.push_back(v);
  }
  for (LandmarkId id : landmarks) {
    Variable* v = FindLandmark(id);
    if (v == nullptr) {
      return Status::Error("MarginalCovariance: unknown " +
                           IdText("landmark", id));
    }
    if (v->merged_into >= 0) {
      return Status::Error("MarginalCovariance: " + IdText("landmark", id) +
                           " was merged into " +
                           IdText("landmark", MergedInto(id)) +
                           " (ask for that one)");
    }
    if (v->marginalised) {
      return Status::Error("MarginalCovariance: " + IdText("landmark", id) +
                           " was marginalised");
    }
    vars.push_back(v);
  }
  FixGaugeIfNeeded();
  if (backend == CovarianceBackend::kCholmodColumns) {
    // Free blocks in a fixed order; the requested ones map to columns. Only
    // the live variables and their factor lists are visited: factors_ keeps
    // a null slot per removed factor, so walking it would make every query
    // (once a step with the opportunistic policy and in the planners) grow
    // with the length of the run under fixed-lag marginalisation.
    std::vector<Variable*> live;
    for (int o : active_orders_) live.push_back(pose_order_[o]);
    for (auto& [id, v] : landmarks_) {
      if (!v->marginalised) live.push_back(v.get());
    }
    for (Variable* v : live) {
      v->column = -1;
      for (int fi : v->factors) {
        for (Variable* u : factors_[fi]->variables) u->column = -1;
      }
    }
    for (Variable* v : vars) v->column = -1;
    int columns = 0;
    for (Variable* v : live) {
      // Unobserved variables have no column in J (and no information).
      if (v->constant || v->factors.empty()) continue;
      v->column = columns;
      columns += v->size();
    }
    std::vector<int> wanted;
    std::vector<int> wanted_rows;  // row in the output, -1 = constant
    int total = 0;
    for (const Variable* v : vars) {
      if (!v->constant && v->factors.empty()) {
        return Status::Error(
            "MarginalCovariance: " +
            IdText(v->type == Variable::Type::kPose ? "pose" : "landmark",
                   v->id) +
            " has no factors: its covariance is unbounded");
      }
      for (int i = 0; i < v->size(); ++i) {
        if (v->column >= 0) wanted.push_back(v->column + i);
        wanted_rows.push_back(v->column >= 0 ? total + i : -1);
      }
      total += v->size();
    }
    // H = J^T J assembled blockwise from the live factors, upper triangle
    // only; a marginalisation prior adds its stored U^T U.
    std::vector<Eigen::Triplet<double, int>> triplets;
    LinearBuffers lin;
    std::vector<int> at;
    std::vector<int> live_factors;
    for (Variable* v : live) {
      if (v->column < 0) continue;
      for (int fi : v->factors) {
        // Each factor once: at the first of its variables with a column.
        for (const Variable* u : factors_[fi]->variables) {
          if (u->column < 0) continue;
          if (u == v) live_factors.push_back(fi);
          break;
        }
      }
    }
    // In storage order: the walk over the factors stays sequential.
    std::sort(live_factors.begin(), live_factors.end());
    for (int fi : live_factors) {
      const Factor& f = *factors_[fi];
      const bool prior = f.marginal_prior && f.prior_information.size() > 0;
      if (!prior && !LineariseInto(f, &lin)) {
        return Status::Error(
            "MarginalCovariance: a factor does not evaluate to a finite "
            "residual at the current estimate");
      }
      at.clear();
      int o = 0;
      for (const Variable* v : f.variables) {
        at.push_back(o);
        o += v->size();
      }
      for (size_t i = 0; i < f.variables.size(); ++i) {
        const int ci = f.variables[i]->column;
        if (ci < 0) continue;
        const int si = f.variables[i]->size();
        for (size_t j = 0; j < f.variables.size(); ++j) {
          const int cj = f.variables[j]->column;
          if (cj < 0 || ci > cj) continue;
          const int sj = f.variables[j]->size();
          for (int bj = 0; bj < sj; ++bj) {
            for (int ai = 0; ai < si; ++ai) {
              const int row = ci + ai;
              const int col = cj + bj;
              if (row > col) continue;
              double value;
              if (prior) {
                value = f.prior_information(at[i] + ai, at[j] + bj);
              } else {
                // (J_i^T J_j)(ai, bj) with the row-major dim x s blocks.
                const double* ji = lin.blocks[i];
                const double* jj = lin.blocks[j];
                value = 0.0;
                for (int d = 0; d < f.dim; ++d) {
                  value += ji[d * si + ai] * jj[d * sj + bj];
                }
              }
              triplets.emplace_back(row, col, value);
            }
          }
        }
      }
    }
    Eigen::SparseMatrix<double, Eigen::ColMajor, int> information(columns,
                                                                  columns);
    information.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::MatrixXd reduced;
    Status st = CholmodCovariance(information, wanted, &reduced);
    if (!st.ok()) return Status::Error("MarginalCovariance: " + st.message());
    covariance->setZero(total, total);
    std::vector<int> rows;
    for (int r : wanted_rows) {
      if (r >= 0) rows.push_back(r);
    }
    for (size_t a = 0; a < rows.size(); ++a) {
      for (size_t b = 0; b < rows.size(); ++b) {
        (*covariance)(rows[a], rows[b]) = reduced(a, b);
      }
    }
    return Status::Ok();
  }
  if (backend == CovarianceBackend::kCeresDenseSvd) {
    // DENSE_SVD silently pseudo-inverts exact null spaces (it ignores zero
    // eigenvalues); a rank-deficient system must be an error, so check the
    // spectrum of J^T J here (DENSE_SVD is for small problems anyway).
    ceres::Problem::EvaluateOptions eo;
    for (int o : active_orders_) {
      Variable* v = pose_order_[o];
      if (!v->constant && !v->factors.empty()) {
        eo.parameter_blocks.push_back(v->value);
      }
    }
    for (auto& [id, v] : landmarks_) {
      if (!v->factors.empty()) eo.parameter_blocks.push_back(v->value);
    }
    ceres::CRSMatrix j;
    if (!problem_->Evaluate(eo, nullptr, nullptr, nullptr, &j)) {
      return Status::Error("MarginalCovariance: the problem does not evaluate");
    }
    Eigen::MatrixXd dense = Eigen::MatrixXd::Zero(j.num_rows, j.num_cols);
    for (int r = 0; r < j.num_rows; ++r) {
      for (int k = j.rows[r]; k < j.rows[r + 1]; ++k)
        dense(r, j.cols[k]) = j.values[k];
    }
    const Eigen::VectorXd lambda =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense.transpose() *
                                                       dense)
            .eigenvalues();
    if (lambda.size() > 0 && !(lambda.minCoeff() > 1e-12 * lambda.maxCoeff())) {
      return Status::Error(
          "MarginalCovariance: the information matrix is rank deficient or "
          "ill-conditioned (smallest/largest eigenvalue " +
          std::to_string(lambda.minCoeff() / lambda.maxCoeff()) + ")");
    }
  }
  ceres::Covariance::Options co;
  co.algorithm_type = backend == CovarianceBackend::kCeresDenseSvd
                          ? ceres::DENSE_SVD
                          : ceres::SPARSE_QR;
  co.null_space_rank = 0;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (size_t i = 0; i < vars.size(); ++i) {
    for (size_t j = i; j < vars.size(); ++j) {
      pairs.emplace_back(vars[i]->value, vars[j]->value);
    }
  }
  if (!cov.Compute(pairs, problem_.get())) {
    return Status::Error(
        "MarginalCovariance: the information matrix is rank deficient or "
        "ill-conditioned (is the gauge fixed, is every landmark observed "
        "enough?)");
  }
  int total = 0;
  std::vector<int> offset;
  for (const Variable* v : vars) {
    offset.push_back(total);
    total += v->size();
  }
  covariance->setZero(total, total);
  for (size_t i = 0; i < vars.size(); ++i) {
    for (size_t j = i; j < vars.size(); ++j) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>
          block(vars[i]->size(), vars[j]->size());
      cov.GetCovarianceBlock(vars[i]->value, vars[j]->value, block.data());
      covariance->block(offset[i], offset[j], vars[i]->size(),
                        vars[j]->size()) = block;
      covariance->block(offset[j], offset[i], vars[j]->size(),
                        vars[i]->size()) = block.transpose();
    }
  }
  return Status::Ok();
}

}  // namespace splam

namespace splam {

// Thesis Appendix C, the modern way: linearise every factor touching the
// poses at the current estimate, take the Schur complement onto their Markov
// blanket, and keep it as one GaussianPriorFactor with a fixed linearisation
// point.
Status Smoother::Marginalize(const std::vector<PoseId>& ids,
                             LandmarkMarginalization landmarks) {
  if (ids.empty()) return Status::Ok();
  if (first_new_factor_ != factors_.size() ||
      first_new_pose_ != pose_order_.size()) {
    return Status::Error(
        "Marginalize: factors or poses were added since the last Update() or "
        "Solve(); solve first so that the linearisation point is an estimate");
  }
  FixGaugeIfNeeded();
  std::vector<Variable*> m_vars;
  std::unordered_set<Variable*> m_set;
  for (PoseId id : ids) {
    Variable* v = FindPose(id);
    if (v == nullptr)
      return Status::Error("Marginalize: unknown " + IdText("pose", id));
    if (v->marginalised) {
      return Status::Error("Marginalize: " + IdText("pose", id) +
                           " is already marginalised");
    }
    if (v->constant) {
      return Status::Error("Marginalize: " + IdText("pose", id) +
                           " is the gauge anchor (held constant); removing it "
                           "would leave the problem without a gauge");
    }
    if (m_set.insert(v).second) m_vars.push_back(v);
  }
  if (static_cast<int>(m_vars.size()) >= num_active_poses()) {
    return Status::Error(
        "Marginalize: cannot marginalise every remaining pose");
  }
  const size_t num_pose_vars = m_vars.size();
  if (landmarks == LandmarkMarginalization::kMarginaliseUnseen) {
    // Landmarks next to M whose every factor is a marginalisation prior or
    // reaches a pose of M: no kept pose sees them.
    std::unordered_set<Variable*> checked;
    for (size_t i = 0; i < num_pose_vars; ++i) {
      for (int fi : m_vars[i]->factors) {
        for (Variable* l : factors_[fi]->variables) {
          if (l->type == Variable::Type::kPose || l->constant ||
              !checked.insert(l).second) {
            continue;
          }
          const bool unseen =
              std::all_of(l->factors.begin(), l->factors.end(), [&](int lfi) {
                const Factor& lf = *factors_[lfi];
                if (lf.marginal_prior) return true;
                return std::any_of(
                    lf.variables.begin(), lf.variables.end(),
                    [&](Variable* u) { return m_set.count(u) != 0; });
              });
          if (unseen) m_vars.push_back(l);
        }
      }
    }
    for (size_t i = num_pose_vars; i < m_vars.size(); ++i)
      m_set.insert(m_vars[i]);
  }
  // Two tries at most: with the unseen landmarks, then (if M is not
  // determined with them) with the poses alone.
  for (;;) {
    bool undetermined = false;
    Status st =
        MarginalizeVariables(m_vars, m_set, num_pose_vars, &undetermined);
    if (st.ok() || !undetermined || m_vars.size() == num_pose_vars) return st;
    for (size_t i = num_pose_vars; i < m_vars.size(); ++i)
      m_set.erase(m_vars[i]);
    m_vars.resize(num_pose_vars);
  }
}

Status Smoother::MarginalizeVariables(
    const std::vector<Variable*>& m_vars,
    const std::unordered_set<Variable*>& m_set, size_t num_pose_vars,
    bool* undetermined) {
  *undetermined = false;
  // Factors touching M, and the Markov blanket B (free variables only: a
  // constant neighbour just contributes through its fixed value).
  std::vector<int> f_m;
  {
    std::unordered_set<int> seen;
    for (Variable* v : m_vars) {
      for (int fi : v->factors) {
        if (seen.insert(fi).second) f_m.push_back(fi);
      }
    }
    std::sort(f_m.begin(), f_m.end());
  }
  std::vector<Variable*> b_vars;
  std::unordered_map<Variable*, int> offset;
  int n_m = 0;
  for (Variable* v : m_vars) {
    offset[v] = n_m;
    n_m += v->size();
  }
  int n_b = 0;
  for (int fi : f_m) {
    for (Variable* v : factors_[fi]->variables) {
      if (m_set.count(v) || v->constant || offset.count(v)) continue;
      offset[v] = n_m + n_b;
      n_b += v->size();
      b_vars.push_back(v);
    }
  }
  const int n = n_m + n_b;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  // Adds a factor's gradient blocks and Hessian blocks (i, j over its
  // variables, sizes si, sj) at the variables' offsets in [M, B].
  auto scatter = [&](const Factor& f, auto&& gradient, auto&& hessian) {
    for (size_t i = 0; i < f.variables.size(); ++i) {
      auto oi = offset.find(f.variables[i]);
      if (oi == offset.end()) continue;
      const int si = f.variables[i]->size();
      g.segment(oi->second, si) += gradient(i, si);
      for (size_t j = 0; j < f.variables.size(); ++j) {
        auto oj = offset.find(f.variables[j]);
        if (oj == offset.end()) continue;
        const int sj = f.variables[j]->size();
        h.block(oi->second, oj->second, si, sj) += hessian(i, j, si, sj);
      }
    }
  };
  for (int fi : f_m) {
    const Factor& f = *factors_[fi];
    if (f.marginal_prior && f.prior_information.size() > 0) {
      // r = U (x (-) x0) with an identity Minus Jacobian (ambient
      // coordinates): J^T J = U^T U and J^T r = U^T U (x (-) x0).
      Eigen::VectorXd grad;
      std::vector<int> at;
      if (!PriorGradient(f, &grad, &at)) {
        return Status::Error(
            "Marginalize: the marginalisation prior does not "
            "evaluate to a finite residual at the current estimate");
      }
      scatter(
          f, [&](size_t i, int si) { return grad.segment(at[i], si); },
          [&](size_t i, size_t j, int si, int sj) {
            return f.prior_information.block(at[i], at[j], si, sj);
          });
      continue;
    }
    Eigen::VectorXd r;
    std::vector<Eigen::MatrixXd> jac;
    if (!Linearise(f, &r, &jac)) {
      return Status::Error(
          "Marginalize: a factor of the poses does not evaluate "
          "to a finite residual at the current estimate");
    }
    scatter(
        f, [&](size_t i, int) { return jac[i].transpose() * r; },
        [&](size_t i, size_t j, int, int) {
          return jac[i].transpose() * jac[j];
        });
  }
  const Eigen::MatrixXd h_mm = h.topLeftCorner(n_m, n_m);
  Eigen::LLT<Eigen::MatrixXd> llt(h_mm);
  if (llt.info() != Eigen::Success) {
    *undetermined = true;
    return Status::Error(
        "Marginalize: the poses are not determined by their factors (their "
        "information block is singular)");
  }
  std::vector<PoseHistory> history(num_pose_vars);
  for (size_t i = 0; i < num_pose_vars; ++i) {
    Variable* v = m_vars[i];
    for (int fi : v->factors) {
      const Factor& f = *factors_[fi];
      if (IsLandmarkEdge(f.kind) && !f.marginal_prior) {
        history[i].observed_landmarks.push_back(f.variables[1]->id);
      }
    }
  }
  std::unique_ptr<GaussianPriorFactor> prior;
  Eigen::MatrixXd prior_information;
  if (n_b > 0) {
    const Eigen::MatrixXd h_bm = h.bottomLeftCorner(n_b, n_m);
    const Eigen::MatrixXd h_bb = h.bottomRightCorner(n_b, n_b);
    Eigen::MatrixXd h_schur = h_bb - h_bm * llt.solve(h_bm.transpose());
    h_schur = 0.5 * (h_schur + h_schur.transpose()).eval();
    const Eigen::VectorXd g_schur = g.tail(n_b) - h_bm * llt.solve(g.head(n_m));
    // Square root of the Schur complement. Cholesky when it is well
    // conditioned (n^3/3; U = L^T, everything kept). Otherwise (a blanket
    // without the anchor carries only relative information: a gauge null
    // space) an eigendecomposition keeps the informative directions only.
    Eigen::MatrixXd u;
    Eigen::VectorXd delta;  // Gauss-Newton minimiser: the prior's mean - x.
    Eigen::MatrixXd information;
    Eigen::LLT<Eigen::MatrixXd> schur_llt(h_schur);
    bool cholesky = schur_llt.info() == Eigen::Success;
    if (cholesky) {
      const Eigen::VectorXd pivots = schur_llt.matrixLLT().diagonal();
      const double p_min = pivots.cwiseAbs2().minCoeff();
      const double p_max = pivots.cwiseAbs2().maxCoeff();
      cholesky = p_min > 1e-10 * p_max;
    }
    if (cholesky) {
      u = schur_llt.matrixU();
      delta = -schur_llt.solve(g_schur);
      information = std::move(h_schur);
    } else {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(h_schur);
      const Eigen::VectorXd& lambda = eig.eigenvalues();
      const double lambda_max = lambda.maxCoeff();
      std::vector<int> keep;
      for (int i = 0; i < n_b; ++i) {
        if (lambda(i) > 1e-10 * std::max(lambda_max, 1e-300)) keep.push_back(i);
      }
      u.resize(keep.size(), n_b);
      delta = Eigen::VectorXd::Zero(n_b);
      for (size_t k = 0; k < keep.size(); ++k) {
        const Eigen::VectorXd vk = eig.eigenvectors().col(keep[k]);
        u.row(k) = std::sqrt(lambda(keep[k])) * vk.transpose();
        delta -= vk * (vk.dot(g_schur) / lambda(keep[k]));
      }
      if (!keep.empty()) information = u.transpose() * u;
    }
    if (u.rows() > 0) {
      std::vector<PriorBlock> blocks;
      Eigen::VectorXd x0(n_b);
      int o = 0;
      for (Variable* v : b_vars) {
        PriorBlock pb;
        pb.size = v->size();
        pb.angle_index = v->type == Variable::Type::kPose   ? 2
                         : v->type == Variable::Type::kLine ? 0
                                                            : -1;
        blocks.push_back(pb);
        for (int i = 0; i < v->size(); ++i)
          x0(o + i) = v->value[i] + delta(o + i);
        if (pb.angle_index >= 0)
          x0(o + pb.angle_index) = WrapAngle(x0(o + pb.angle_index));
        o += v->size();
      }
      Status st;
      prior = GaussianPriorFactor::Create(blocks, x0, u, &st);
      if (!st.ok()) return Status::Error("Marginalize: " + st.message());
      prior_information = std::move(information);
    }
  }
  // Commit: remove M's factors and parameter blocks, add the prior.
  for (int fi : f_m) {
    Factor& f = *factors_[fi];
    problem_->RemoveResidualBlock(f.block);
    ++num_removed_factors_;
    for (Variable* v : f.variables) {
      auto& list = v->factors;
      list.erase(std::remove(list.begin(), list.end(), fi), list.end());
    }
    // Nothing reads a removed factor again: free it (a replaced
    // marginalisation prior is a dense n x n matrix) so that memory stays
    // flat once marginalisation bounds the state. Its slot stays (indices
    // into factors_ are ids) as nullptr.
    factors_[fi].reset();
  }
  for (size_t i = 0; i < m_vars.size(); ++i) {
    Variable* v = m_vars[i];
    problem_->RemoveParameterBlock(v->value);
    v->marginalised = true;
    if (i >= num_pose_vars) {
      ++num_marginalised_landmarks_;
      continue;
    }
    active_orders_.erase(v->order);
    v->observed = std::move(history[i].observed_landmarks);
    ++num_marginalised_;
  }
  if (prior != nullptr) {
    const int dim = prior->num_residuals();
    AddFactor(std::move(prior), b_vars, EdgeKind::kPosePrior,
              FactorFamily::kPrior, dim, Eigen::Vector3d::Zero(),
              /*robust=*/false);
    factors_.back()->marginal_prior = true;
    factors_.back()->prior_information = std::move(prior_information);
  }
  // The prior carries no new information: nothing for the next Update().
  first_new_factor_ = factors_.size();
  return Status::Ok();
}

bool Smoother::IsMarginalised(PoseId id) const {
  const Variable* v = FindPose(id);
  return v != nullptr && v->marginalised;
}

bool Smoother::IsLandmarkMarginalised(LandmarkId id) const {
  const Variable* v = FindLandmark(id);
  return v != nullptr && v->marginalised && v->merged_into < 0;
}

LandmarkId Smoother::MergedInto(LandmarkId id) const {
  const Variable* v = FindLandmark(id);
  if (v == nullptr || v->merged_into < 0) return -1;
  while (v->merged_into >= 0) v = FindLandmark(v->merged_into);
  return v->id;
}

Status Smoother::MergeLandmark(LandmarkId from, LandmarkId into,
                               const Eigen::Vector2d* into_start) {
  Variable* vf = FindLandmark(from);
  Variable* vi = FindLandmark(into);
  const std::string what = "MergeLandmark(" + std::to_string(from) + " -> " +
                           std::to_string(into) + "): ";
  if (vf == nullptr || vi == nullptr) {
    return Status::Error(what + "unknown " +
                         IdText("landmark", vf == nullptr ? from : into));
  }
  if (from == into) return Status::Error(what + "a landmark into itself");
  for (const Variable* v : {vf, vi}) {
    if (v->merged_into >= 0 || v->marginalised) {
      return Status::Error(what + IdText("landmark", v->id) + " was " +
                           (v->merged_into >= 0 ? "merged" : "marginalised"));
    }
    if (!v->initialised) {
      return Status::Error(what + IdText("landmark", v->id) +
                           " is not initialised yet (call Update first)");
    }
  }
  if (vf->type != vi->type) {
    return Status::Error(what + "the landmarks are of different kinds");
  }
  if (first_new_factor_ != factors_.size()) {
    return Status::Error(what +
                         "factors added since the last Update() or Solve()");
  }
  for (int fi : vf->factors) {
    if (factors_[fi]->marginal_prior) {
      return Status::Error(what + IdText("landmark", from) +
                           " is in a marginalisation prior");
    }
  }
  if (into_start != nullptr && !into_start->allFinite()) {
    return Status::Error(what + "the start value is not finite");
  }
  if (into_start != nullptr) {
    const bool line = vi->type == Variable::Type::kLine;
    vi->value[0] = line ? WrapAngle((*into_start)(0)) : (*into_start)(0);
    vi->value[1] = (*into_start)(1);
  }
  // Each factor of `from` leaves the problem and comes back, the same cost
  // and loss, on `into`: appended, so the next Update() sees it as new.
  const std::vector<int> moved = vf->factors;
  for (int fi : moved) {
    std::unique_ptr<Factor> f = std::move(factors_[fi]);
    problem_->RemoveResidualBlock(f->block);
    ++num_removed_factors_;
    for (Variable*& v : f->variables) {
      auto& list = v->factors;
      list.erase(std::remove(list.begin(), list.end(), fi), list.end());
      if (v == vf) v = vi;
    }
    Register(std::move(f));
  }
  problem_->RemoveParameterBlock(vf->value);
  vf->marginalised = true;  // out of the problem, as a removed landmark
  vf->merged_into = into;
  return Status::Ok();
}

std::vector<LandmarkId> Smoother::ActiveLandmarks(LandmarkKind kind) const {
  const Variable::Type type = kind == LandmarkKind::kLine
                                  ? Variable::Type::kLine
                                  : Variable::Type::kPoint;
  std::vector<LandmarkId> ids;
  for (const auto& [id, v] : landmarks_) {
    if (v->type == type && v->initialised && !v->marginalised)
      ids.push_back(id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

bool Smoother::History(PoseId id, PoseHistory* history) const {
  const Variable* v = FindPose(id);
  if (v == nullptr || !v->marginalised) return false;
  history->T_w_at_removal =
      Eigen::Vector3d(v->value[0], v->value[1], v->value[2]);
  history->observed_landmarks = v->observed;
  return true;
}

std::vector<PoseId> Smoother::ActivePoses() const {
  std::vector<PoseId> out;
  for (int o : active_orders_) out.push_back(pose_order_[o]->id);
  return out;
}

}  // namespace splam
