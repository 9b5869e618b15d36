#include "planning/mode_machine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace splam {
namespace {

double MaxEigenvalue2(const Eigen::Matrix2d& m) {
  const double a = m(0, 0), b = 0.5 * (m(0, 1) + m(1, 0)), c = m(1, 1);
  const double half = 0.5 * (a - c);
  return 0.5 * (a + c) + std::sqrt(half * half + b * b);
}

std::string Num(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v;
  return os.str();
}

}  // namespace

const char* ActiveModeName(ActiveMode mode) {
  switch (mode) {
    case ActiveMode::kNone:
      return "none";
    case ActiveMode::kExplore:
      return "explore";
    case ActiveMode::kImproveLocalisation:
      return "improve_localisation";
    case ActiveMode::kImproveMap:
      return "improve_map";
  }
  return "?";
}

bool ModeThresholds::IsValid(std::string* error) const {
  for (double t : {well_defined, poorly_defined, localise_robot, map_feature}) {
    if (!(t > 0.0) || !std::isfinite(t)) {
      *error = "mode thresholds must be finite and > 0";
      return false;
    }
  }
  if (!(localise_release > 0.0 && localise_release <= 1.0)) {
    *error = "localise_release must be in (0, 1]";
    return false;
  }
  if (!(well_defined < poorly_defined)) {
    *error = "well-defined threshold must be below the poorly-defined one";
    return false;
  }
  return true;
}

ExplorationGrid::ExplorationGrid(double half_size_m, double spacing_m) {
  const double ratio = 2.0 * half_size_m / spacing_m;
  const int cells =
      (ratio >= 1.0 && ratio < 1000.0)
          ? static_cast<int>(std::floor(ratio + 1e-9))
          : (ratio >= 1000.0 ? 1000 : 1);  // NaN / tiny spacing: clamped
  const double step = 2.0 * half_size_m / cells;
  for (int i = 0; i < cells; ++i) {
    for (int j = 0; j < cells; ++j) {
      remaining_.emplace_back(-half_size_m + (i + 0.5) * step,
                              -half_size_m + (j + 0.5) * step);
    }
  }
  total_ = static_cast<int>(remaining_.size());
}

int ExplorationGrid::RemoveSeen(const Eigen::Vector3d& pose,
                                const PointSensor& sensor) {
  const size_t before = remaining_.size();
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(before);
  for (const Eigen::Vector2d& p : remaining_) {
    if (!sensor.Sees(pose, p)) kept.push_back(p);
  }
  remaining_.swap(kept);
  return static_cast<int>(before - remaining_.size());
}

int ExplorationGrid::RemoveInRange(const Eigen::Vector2d& xy, double range_m) {
  const size_t before = remaining_.size();
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(before);
  for (const Eigen::Vector2d& p : remaining_) {
    if (!((p - xy).norm() <= range_m)) kept.push_back(p);
  }
  remaining_.swap(kept);
  return static_cast<int>(before - remaining_.size());
}

double ExplorationGrid::CoveragePct() const {
  if (total_ == 0) return 100.0;
  return 100.0 * (total_ - static_cast<int>(remaining_.size())) / total_;
}

int ExplorationGrid::Nearest(const Eigen::Vector2d& p) const {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < remaining_.size(); ++i) {
    const double d = (remaining_[i] - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

ModeInput ModeInputFromState(const SlamPrediction& state) {
  ModeInput input;
  input.pose = state.mean.head<3>();
  input.robot_max_eigenvalue =
      MaxEigenvalue2(state.covariance.topLeftCorner<2, 2>());
  const int J = (static_cast<int>(state.mean.size()) - 3) / 2;
  for (int j = 0; j < J; ++j) {
    input.features.push_back(state.mean.segment<2>(3 + 2 * j));
    input.feature_max_eigenvalue.push_back(
        MaxEigenvalue2(state.covariance.block<2, 2>(3 + 2 * j, 3 + 2 * j)));
  }
  return input;
}

ModeDecision ModeMachine::Decide(const ModeInput& in,
                                 const ExplorationGrid& grid) const {
  const Eigen::Vector2d xy = in.pose.head<2>();
  const int J = static_cast<int>(in.features.size());
  // Nearest feature satisfying `pred`, else the extreme by `better`.
  auto select = [&](auto pred, auto better) {
    int nearest = -1, extreme = -1;
    double nd = std::numeric_limits<double>::infinity();
    for (int j = 0; j < J; ++j) {
      if (pred(in.feature_max_eigenvalue[j])) {
        const double d = (in.features[j] - xy).squaredNorm();
        if (d < nd) {
          nd = d;
          nearest = j;
        }
      }
      if (extreme < 0 || better(in.feature_max_eigenvalue[j],
                                in.feature_max_eigenvalue[extreme])) {
        extreme = j;
      }
    }
    return nearest >= 0 ? nearest : extreme;
  };
  double worst = 0.0;
  for (double e : in.feature_max_eigenvalue) worst = std::max(worst, e);
  const bool stage_one = !grid.remaining().empty();
  ModeDecision d;
  auto improve_map = [&](const std::string& why) {
    d.mode = ActiveMode::kImproveMap;
    d.feature = select([&](double e) { return e > thresholds_.poorly_defined; },
                       [](double a, double b) { return a > b; });
    d.reference = in.features[d.feature];
    d.reason = why + "; feature " + std::to_string(d.feature) + " max eig " +
               Num(in.feature_max_eigenvalue[d.feature]);
  };
  // Hysteresis: once improving localisation, it goes on until the robot is
  // below localise_release times the threshold.
  const double localise_at =
      current_.mode == ActiveMode::kImproveLocalisation
          ? thresholds_.localise_release * thresholds_.localise_robot
          : thresholds_.localise_robot;
  if (J > 0 && in.robot_max_eigenvalue > localise_at) {
    d.mode = ActiveMode::kImproveLocalisation;
    d.feature = select([&](double e) { return e < thresholds_.well_defined; },
                       [](double a, double b) { return a < b; });
    d.reference = in.features[d.feature];
    d.reason = "robot max eig " + Num(in.robot_max_eigenvalue) + " > " +
               Num(localise_at) + "; feature " + std::to_string(d.feature) +
               " max eig " + Num(in.feature_max_eigenvalue[d.feature]);
  } else if (J > 0 && worst > thresholds_.map_feature) {
    improve_map("feature max eig " + Num(worst) + " > " +
                Num(thresholds_.map_feature));
  } else if (stage_one) {
    d.mode = ActiveMode::kExplore;
    const int k = grid.Nearest(xy);
    d.reference = grid.remaining()[k];
    d.reason = "robot and map below thresholds; " +
               std::to_string(grid.remaining().size()) +
               " exploration points left";
  } else if (J > 0 && thresholds_.stage_two_tour) {
    d.mode = ActiveMode::kImproveMap;
    for (int j = 0; j < J; ++j) {
      const bool visited = j < static_cast<int>(toured_.size()) && toured_[j];
      if (!visited &&
          (d.feature < 0 || in.feature_max_eigenvalue[j] >
                                in.feature_max_eigenvalue[d.feature])) {
        d.feature = j;
      }
    }
    if (d.feature < 0) d.feature = 0;  // unreachable: a round resets
    d.reference = in.features[d.feature];
    d.reason = "stage (ii) tour: feature " + std::to_string(d.feature) +
               " max eig " + Num(in.feature_max_eigenvalue[d.feature]);
  } else if (J > 0) {
    improve_map("stage (ii): area explored");
  } else {
    d.reason = "no features and nothing to explore";
  }
  return d;
}

void ModeMachine::MarkToured(int feature, int num_features) {
  if (feature < 0 || feature >= num_features) return;
  toured_.resize(num_features, false);
  toured_[feature] = true;
  if (std::find(toured_.begin(), toured_.end(), false) == toured_.end()) {
    toured_.assign(num_features, false);  // round complete
  }
}

bool ModeMachine::ReferenceReached(const ModeInput& in,
                                   const ExplorationGrid& grid) const {
  switch (current_.mode) {
    case ActiveMode::kNone:
      return true;
    case ActiveMode::kExplore:
      for (const Eigen::Vector2d& p : grid.remaining()) {
        if (p == current_.reference) return false;
      }
      return true;  // removed = seen
    case ActiveMode::kImproveLocalisation:
    case ActiveMode::kImproveMap:
      if (current_.feature < 0 ||
          current_.feature >= static_cast<int>(in.features.size())) {
        return true;
      }
      return sensor_.Sees(in.pose, in.features[current_.feature]);
  }
  return true;
}

const ModeDecision& ModeMachine::Step(int step, const ModeInput& input,
                                      const ExplorationGrid& grid) {
  const bool lost = current_.mode != ActiveMode::kImproveLocalisation &&
                    !input.features.empty() &&
                    input.robot_max_eigenvalue > thresholds_.localise_robot;
  const bool explored_now =  // stage (ii) switches off exploring
      current_.mode == ActiveMode::kExplore && grid.remaining().empty();
  const bool reached = ReferenceReached(input, grid);
  if (reached && thresholds_.stage_two_tour && grid.remaining().empty() &&
      current_.mode == ActiveMode::kImproveMap) {
    MarkToured(current_.feature, static_cast<int>(input.features.size()));
  }
  if (lost || explored_now || reached) {
    const ActiveMode before = current_.mode;
    current_ = Decide(input, grid);
    if (current_.mode != ActiveMode::kNone) {
      current_.reason = (lost ? std::string("event b: ")
                              : std::string("event a: reference reached; ")) +
                        current_.reason;
    }
    if (current_.mode != before) {
      log_.push_back({step, before, current_.mode, current_.reason});
    }
  } else if (current_.feature >= 0) {
    current_.reference = input.features[current_.feature];  // estimate moved
  }
  return current_;
}

}  // namespace splam
