# frontend: raw sensor data -> observations (line extraction with covariance,
# segment map, data association). Depends on factors only.
splam_add_library(frontend
  SOURCES line_extraction.cc segment_map.cc
  PUBLIC_DEPS splam::factors)
