splam_add_library(frontend
  SOURCES data_association.cc
  PUBLIC_DEPS splam::factors Eigen3::Eigen)
