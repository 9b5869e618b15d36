# frontend: raw sensor data -> observations (line extraction with covariance,
# segment map, data association). Depends on factors only.
splam_add_library(frontend
  SOURCES correlative_matcher.cc data_association.cc line_extraction.cc
          loop_closure.cc odometry_calibration.cc
          scan_matcher.cc segment_map.cc
  PUBLIC_DEPS splam::factors Eigen3::Eigen)
