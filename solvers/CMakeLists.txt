splam_add_library(solvers
  SOURCES smoother.cc graph_runner.cc cholmod_covariance.cc eif.cc
  PUBLIC_DEPS splam::factors Ceres::ceres
  PRIVATE_DEPS SuiteSparse::CHOLMOD)
