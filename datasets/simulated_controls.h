// The measured controls of a simulated run, grouped per graph pose: entry i
// holds the controls that move the robot from graph pose i-1 to pose i (entry
// 0 is empty). This is what an EKF predicting at every control step needs
// (solvers/ekf_runner.h GraphToEkfSteps), next to the graph's odometry edges
// that integrate the same controls.
#pragma once

#include <vector>

#include "factors/motion_model.h"

namespace splam {

inline std::vector<std::vector<UnicycleControl>> ControlsPerPose(
    const std::vector<UnicycleControl>& measured_controls,
    const std::vector<int>& pose_steps) {
  std::vector<std::vector<UnicycleControl>> out(pose_steps.size());
  for (size_t i = 1; i < pose_steps.size(); ++i) {
    for (int k = pose_steps[i - 1]; k < pose_steps[i]; ++k) {
      out[i].push_back(measured_controls[k]);
    }
  }
  return out;
}

}  // namespace splam
