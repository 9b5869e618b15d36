splam_add_library(factors
  SOURCES chi_square.cc gaussian_prior_factor.cc motion_model.cc robust_loss.cc
  PUBLIC_DEPS Ceres::ceres Eigen3::Eigen)
