# Replays every file under tests/fuzz/corpus/ and tests/fuzz/regressions/
# through the fuzz harnesses in the normal build (no clang or libFuzzer
# needed; the sanitizer pass of scripts/test.sh runs it under ASan+UBSan).
# Added by tests/CMakeLists.txt's list of test folders ("fuzz/regressions").
include(${CMAKE_CURRENT_LIST_DIR}/../harnesses.cmake)
splam_add_test(fuzz_regression_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/../regression_test.cc
  LIBS splam_fuzz_harnesses splam::datasets)
