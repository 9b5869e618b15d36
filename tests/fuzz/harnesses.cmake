# The harness bodies, shared by the fuzzers (tests/fuzz/CMakeLists.txt) and the
# regression test (tests/fuzz/regressions/CMakeLists.txt); whichever comes
# first defines the target.
include_guard(GLOBAL)
add_library(splam_fuzz_harnesses STATIC ${CMAKE_CURRENT_LIST_DIR}/harnesses.cc)
target_link_libraries(splam_fuzz_harnesses
  PUBLIC splam::datasets splam::solvers splam::frontend
  PRIVATE splam_warnings)
