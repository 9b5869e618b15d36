splam_add_library(solvers
  SOURCES smoother.cc graph_runner.cc cholmod_covariance.cc eif.cc ekf.cc ekf_runner.cc
          estimator_comparison.cc line_slam.cc smoother_association.cc
  PUBLIC_DEPS splam::factors splam::frontend Ceres::ceres
  PRIVATE_DEPS SuiteSparse::CHOLMOD)
