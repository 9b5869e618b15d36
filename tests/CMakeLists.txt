find_package(GTest REQUIRED)
include(GoogleTest)

# One helper registers every test (STYLE rule 14). Tests find the bundled and
# shared datasets through these definitions; tests that need ../shared skip
# with a message when it is absent.
set(SPLAM_SHARED_DATASETS_DIR "${PROJECT_SOURCE_DIR}/../shared/datasets"
    CACHE PATH "Where the large shared datasets live (skipped when absent)")
function(splam_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                        splam_warnings)
  target_compile_definitions(${name} PRIVATE
    SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SPLAM_SHARED_DATASETS_DIR="${SPLAM_SHARED_DATASETS_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

foreach(dir factors datasets frontend solvers viz bin install fuzz/regressions)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
