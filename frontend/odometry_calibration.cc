#include "frontend/odometry_calibration.h"

#include <algorithm>
#include <cmath>

namespace splam {

bool TurnGainOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* what) {
    if (error != nullptr) *error = std::string("turn gain: ") + what;
    return false;
  };
  if (!(min_turn_rad > 0 && min_turn_rad < kPi)) {
    return fail("min_turn_rad must be in (0, pi)");
  }
  if (!(prior_pairs > 0 && std::isfinite(prior_pairs))) {
    return fail("prior_pairs must be positive and finite");
  }
  if (!(prior_turn_rad > 0 && prior_turn_rad < kPi)) {
    return fail("prior_turn_rad must be in (0, pi)");
  }
  if (!(min_gain > 0 && min_gain <= 1 && max_gain >= 1 &&
        std::isfinite(max_gain))) {
    return fail("need 0 < min_gain <= 1 <= max_gain, finite");
  }
  return true;
}

TurnGainEstimator::TurnGainEstimator(const TurnGainOptions& options)
    : options_(options) {}

Status TurnGainEstimator::Add(double odometry_turn_rad,
                              double matched_turn_rad) {
  std::string error;
  if (!options_.IsValid(&error)) return Status::Error(error);
  if (!std::isfinite(odometry_turn_rad) || !std::isfinite(matched_turn_rad)) {
    return Status::Error("turn gain: non-finite turn (odometry " +
                         std::to_string(odometry_turn_rad) + ", matched " +
                         std::to_string(matched_turn_rad) + ")");
  }
  const double o = WrapAngle(odometry_turn_rad);
  // The matched turn on the odometry's side of +-pi.
  const double m = o + WrapAngle(matched_turn_rad - o);
  if (std::abs(o) < options_.min_turn_rad) {
    ++skipped_;
    return Status::Ok();
  }
  sum_om_ += o * m;
  sum_oo_ += o * o;
  ++used_;
  return Status::Ok();
}

double TurnGainEstimator::gain() const {
  std::string error;
  if (!options_.IsValid(&error)) return 1.0;
  const double w0 =
      options_.prior_pairs * options_.prior_turn_rad * options_.prior_turn_rad;
  return std::clamp((w0 + sum_om_) / (w0 + sum_oo_), options_.min_gain,
                    options_.max_gain);
}

}  // namespace splam
