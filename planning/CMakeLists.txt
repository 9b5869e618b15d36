# planning: the plug-in (Planner interface + registry, EETS, objectives,
# bearing-only target planning). Depends on factors only; Ceres is used
# privately by the refinement (ceres::GradientProblem), never in the API.
splam_add_library(planning
  SOURCES objective.cc planner.cc target_planning.cc refine.cc
  PUBLIC_DEPS splam::factors Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
find_package(Threads REQUIRED)
target_link_libraries(splam_planning PUBLIC Threads::Threads)

# The receding-horizon mission (planner + EIF + simulated world): a separate
# target so that splam::planning itself stays on factors only.
splam_add_library(planning_mission
  SOURCES target_mission.cc
  PUBLIC_DEPS splam::planning splam::solvers splam::datasets)

# Point-feature active SLAM (thesis ch. 4): the EETS instantiation over the
# EKF-predicted covariance, the attractor and the mode machine, and the closed
# loop with the EKF and the point world (hence solvers and datasets).
splam_add_library(planning_active
  SOURCES point_active_slam.cc attractor.cc mode_machine.cc active_estimator.cc
          active_slam_loop.cc
  PUBLIC_DEPS splam::planning splam::solvers splam::datasets
  PRIVATE_DEPS Ceres::ceres)
