#include "solvers/ekf_runner.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <string>
#include <unordered_map>

namespace splam {
namespace {

std::string Where(const Graph& graph, const Edge& e) {
  std::string s = graph.source;
  if (e.source_line > 0) s += ":" + std::to_string(e.source_line);
  return s;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(
      v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return v[i];
}

}  // namespace

Status GraphToEkfSteps(
    const Graph& graph,
    const std::vector<std::vector<UnicycleControl>>* controls_per_pose,
    std::vector<EkfStep>* steps) {
  std::unordered_map<PoseId, int> index;
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    index[graph.poses[i].id] = static_cast<int>(i);
  }
  if (controls_per_pose != nullptr &&
      controls_per_pose->size() != graph.poses.size()) {
    return Status::Error(graph.source + ": " +
                         std::to_string(controls_per_pose->size()) +
                         " control sequences for " +
                         std::to_string(graph.poses.size()) + " poses");
  }
  std::vector<EkfStep> out(graph.poses.size());
  for (size_t i = 0; i < graph.poses.size(); ++i) {
    out[i].pose = graph.poses[i].id;
    if (controls_per_pose != nullptr) out[i].controls = (*controls_per_pose)[i];
  }
  for (const Edge& e : graph.edges) {
    auto a = index.find(e.pose);
    if (a == index.end()) {
      return Status::Error(Where(graph, e) + ": unknown pose " +
                           std::to_string(e.pose));
    }
    EkfStep& step = out[a->second];
    switch (e.kind) {
      case EdgeKind::kRelativePose: {
        auto b = index.find(e.other);
        if (b == index.end() || b->second != a->second + 1) {
          return Status::Error(
              Where(graph, e) + ": odometry " + std::to_string(e.pose) +
              " -> " + std::to_string(e.other) +
              " does not join consecutive poses (an EKF cannot use loop "
              "closures)");
        }
        EkfStep& next = out[b->second];
        if (next.has_odometry) {
          return Status::Error(Where(graph, e) +
                               ": second odometry edge into " +
                               std::to_string(e.other));
        }
        next.has_odometry = true;
        next.T_ab = e.measurement;
        next.information = e.information;
        break;
      }
      case EdgeKind::kPoint:
      case EdgeKind::kRangeBearing:
      case EdgeKind::kLine: {
        EkfObservation o;
        o.kind = e.kind;
        o.z = e.measurement.head<2>();
        const Eigen::Matrix2d info = e.information.topLeftCorner<2, 2>();
        Eigen::LLT<Eigen::Matrix2d> llt(info);
        if (llt.info() != Eigen::Success) {
          return Status::Error(Where(graph, e) +
                               ": information is not positive definite");
        }
        o.covariance = llt.solve(Eigen::Matrix2d::Identity());
        o.covariance = 0.5 * (o.covariance + o.covariance.transpose());
        o.landmark = e.other;
        step.observations.push_back(o);
        break;
      }
      default:
        return Status::Error(Where(graph, e) +
                             ": the EKF takes odometry, point, range-bearing "
                             "and line edges only");
    }
  }
  for (size_t i = 1; i < out.size(); ++i) {
    if (!out[i].has_odometry && out[i].controls.empty()) {
      return Status::Error(graph.source + ": pose " +
                           std::to_string(out[i].pose) +
                           " has neither odometry nor controls");
    }
  }
  *steps = std::move(out);
  return Status::Ok();
}

Status RunEkf(const std::vector<EkfStep>& steps, const Eigen::Vector3d& T_w_0,
              const Eigen::Matrix3d& P_0, Ekf* ekf, EkfRunSummary* summary,
              const std::function<void(int, const Ekf&)>& after_step) {
  Status s = ekf->Initialize(T_w_0, P_0);
  if (!s.ok()) return s;
  EkfRunSummary out;
  const auto start = std::chrono::steady_clock::now();
  for (size_t k = 0; k < steps.size(); ++k) {
    const EkfStep& step = steps[k];
    const auto t0 = std::chrono::steady_clock::now();
    if (k > 0) {
      if (!step.controls.empty()) {
        for (const UnicycleControl& u : step.controls) {
          s = ekf->Predict(u);
          if (!s.ok()) break;
        }
      } else if (step.has_odometry) {
        s = ekf->PredictRelative(step.T_ab, step.information);
      }
    }
    if (s.ok()) s = ekf->Update(step.observations);
    if (!s.ok()) {
      return Status::Error("EKF step at pose " + std::to_string(step.pose) +
                           ": " + s.message());
    }
    out.step_ms.push_back(std::chrono::duration<double, std::milli>(
                              std::chrono::steady_clock::now() - t0)
                              .count());
    if (after_step) after_step(static_cast<int>(k), *ekf);
  }
  out.steps = static_cast<int>(steps.size());
  out.features = ekf->NumFeatures();
  out.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  out.p50_step_ms = Percentile(out.step_ms, 0.5);
  out.p99_step_ms = Percentile(out.step_ms, 0.99);
  out.max_step_ms = out.step_ms.empty() ? 0.0
                                        : *std::max_element(out.step_ms.begin(),
                                                            out.step_ms.end());
  if (summary != nullptr) *summary = std::move(out);
  return Status::Ok();
}

}  // namespace splam
