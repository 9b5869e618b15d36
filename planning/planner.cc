#include "planning/planner.h"

#include "factors/noise.h"

namespace splam {

Status Belief::Validate() const {
  for (size_t i = 0; i < agent_states.size(); ++i) {
    if (!agent_states[i].allFinite()) {
      return Status::Error("agent " + std::to_string(i) +
                           ": state is not finite");
    }
  }
  if (feature_means.size() != feature_information.size()) {
    return Status::Error("belief: " + std::to_string(feature_means.size()) +
                         " feature means but " +
                         std::to_string(feature_information.size()) +
                         " information blocks");
  }
  for (size_t j = 0; j < feature_means.size(); ++j) {
    const std::string id = "feature " + std::to_string(j);
    const Eigen::MatrixXd& m = feature_information[j];
    if (!feature_means[j].allFinite()) {
      return Status::Error(id + ": mean is not finite");
    }
    if (m.rows() != feature_means[j].size() || m.cols() != m.rows()) {
      return Status::Error(id + ": information is " + std::to_string(m.rows()) +
                           "x" + std::to_string(m.cols()) + ", expected " +
                           std::to_string(feature_means[j].size()) + " square");
    }
    const Status spd = ValidateSpd<Eigen::Dynamic>(m, "information");
    if (!spd.ok()) return Status::Error(id + ": " + spd.message());
  }
  if (joint_covariance.size() > 0 &&
      (!joint_covariance.allFinite() ||
       joint_covariance.rows() != joint_covariance.cols())) {
    return Status::Error("joint covariance is not a finite square matrix");
  }
  return Status::Ok();
}

}  // namespace splam
