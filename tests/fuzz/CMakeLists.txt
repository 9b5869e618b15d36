# libFuzzer harnesses, built when SPLAM_FUZZ=ON (clang only). Run them with
# scripts/fuzz.sh; what they check is in harnesses.h, how and how long they
# ran in docs/reliability.md.
#
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DSPLAM_FUZZ=ON \
#         -DSPLAM_SANITIZE=ON -DBUILD_TESTING=OFF -DBUILD_BENCHMARKS=OFF
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SPLAM_FUZZ=ON needs clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()

# Every splam library gets libFuzzer's coverage instrumentation and the
# sanitizers, so that the fuzzer sees the readers' branches and a bad memory
# access anywhere in them. Ceres and glog are the system's (gcc) builds.
target_compile_options(splam_warnings INTERFACE
  -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
  -fno-omit-frame-pointer)
target_link_options(splam_warnings INTERFACE -fsanitize=address,undefined)

include(${CMAKE_CURRENT_SOURCE_DIR}/harnesses.cmake)

foreach(harness g2o victoria_park format end_to_end incremental laser_log world
        line_extraction)
  add_executable(${harness}_fuzzer ${harness}_fuzzer.cc)
  target_link_libraries(${harness}_fuzzer PRIVATE splam_fuzz_harnesses
                        splam_warnings)
  target_link_options(${harness}_fuzzer PRIVATE -fsanitize=fuzzer)
endforeach()
