splam_add_library(solvers
  SOURCES smoother.cc graph_runner.cc
  PUBLIC_DEPS splam::factors Ceres::ceres)
