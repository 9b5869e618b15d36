splam_add_library(factors
  SOURCES gaussian_prior_factor.cc motion_model.cc
  PUBLIC_DEPS Ceres::ceres Eigen3::Eigen)
