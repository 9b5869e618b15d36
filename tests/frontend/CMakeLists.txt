splam_add_test(frontend_data_association_test
  SOURCES data_association_test.cc
  LIBS splam::frontend)
# The fuzz harness's scan decoder (tests/fuzz/harnesses.h) replays the scans
# the line extraction fuzzer found bugs with.
include(${PROJECT_SOURCE_DIR}/tests/fuzz/harnesses.cmake)
splam_add_test(line_extraction_test SOURCES line_extraction_test.cc
               LIBS splam::frontend splam::datasets splam_fuzz_harnesses)
splam_add_test(segment_map_test SOURCES segment_map_test.cc LIBS splam::frontend)
splam_add_test(scan_matcher_test SOURCES scan_matcher_test.cc
               LIBS splam::frontend splam::datasets)
splam_add_test(loop_closure_test SOURCES loop_closure_test.cc
               LIBS splam::frontend splam::datasets)
splam_add_test(correlative_matcher_test SOURCES correlative_matcher_test.cc
               LIBS splam::frontend splam::datasets)
splam_add_test(odometry_calibration_test SOURCES odometry_calibration_test.cc
               LIBS splam::frontend)
