#include "factors/robust_loss.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace splam {

void DcsLoss::Evaluate(double s, double rho[3]) const {
  if (s <= phi_) {
    rho[0] = s;
    rho[1] = 1.0;
    rho[2] = 0.0;
    return;
  }
  const double d = phi_ + s;
  rho[0] = 3.0 * phi_ - 4.0 * phi_ * phi_ / d;
  rho[1] = 4.0 * phi_ * phi_ / (d * d);
  rho[2] = -8.0 * phi_ * phi_ / (d * d * d);
}

Status ParseLossSpec(const std::string& text, LossSpec* spec) {
  const size_t colon = text.find(':');
  const std::string name = text.substr(0, colon);
  LossSpec s;
  if (name == "none") {
    s.kind = LossKind::kNone;
  } else if (name == "huber") {
    s.kind = LossKind::kHuber;
  } else if (name == "cauchy") {
    s.kind = LossKind::kCauchy;
  } else if (name == "dcs") {
    s.kind = LossKind::kDcs;
  } else {
    return Status::Error(
        "loss '" + text +
        "': expected none, huber[:a], cauchy[:a] or dcs[:phi]");
  }
  if (colon != std::string::npos) {
    if (s.kind == LossKind::kNone) {
      return Status::Error("loss '" + text + "': 'none' takes no scale");
    }
    const std::string number = text.substr(colon + 1);
    char* end = nullptr;
    const double value = std::strtod(number.c_str(), &end);
    if (number.empty() || end != number.c_str() + number.size() ||
        !std::isfinite(value) || !(value > 0.0)) {
      return Status::Error("loss '" + text +
                           "': the scale must be a finite number > 0");
    }
    s.scale = value;
  }
  *spec = s;
  return Status::Ok();
}

std::string LossSpecText(const LossSpec& spec) {
  char scale[32];
  std::snprintf(scale, sizeof(scale), "%g", spec.scale);
  switch (spec.kind) {
    case LossKind::kNone:
      return "none";
    case LossKind::kHuber:
      return std::string("huber:") + scale;
    case LossKind::kCauchy:
      return std::string("cauchy:") + scale;
    case LossKind::kDcs:
      return std::string("dcs:") + scale;
  }
  return "none";
}

std::unique_ptr<ceres::LossFunction> MakeLoss(const LossSpec& spec) {
  switch (spec.kind) {
    case LossKind::kNone:
      return nullptr;
    case LossKind::kHuber:
      return std::make_unique<ceres::HuberLoss>(spec.scale);
    case LossKind::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(spec.scale);
    case LossKind::kDcs:
      return std::make_unique<DcsLoss>(spec.scale);
  }
  return nullptr;
}

void EvaluateLoss(const LossSpec& spec, double s, double rho[3]) {
  const std::unique_ptr<ceres::LossFunction> loss = MakeLoss(spec);
  if (loss == nullptr) {
    rho[0] = s;
    rho[1] = 1.0;
    rho[2] = 0.0;
    return;
  }
  loss->Evaluate(s, rho);
}

}  // namespace splam
