cmake_minimum_required(VERSION 3.16)
project(splam VERSION 0.1.0 LANGUAGES CXX)

# Release unless the user asks otherwise: every number we quote is a Release number.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(CTest)  # defines BUILD_TESTING (ON by default)
option(BUILD_BENCHMARKS "Build the benchmarks in benchmarks/" ON)
option(SPLAM_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SPLAM_FUZZ "Build the libFuzzer harnesses in tests/fuzz (needs clang)" OFF)

find_package(Ceres 2.1 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(gflags REQUIRED)

add_library(splam_warnings INTERFACE)
target_compile_options(splam_warnings INTERFACE -Wall -Wextra)
if(SPLAM_SANITIZE)
  target_compile_options(splam_warnings INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  # Eigen stops trusting malloc's alignment under ASan (__SANITIZE_ADDRESS__)
  # and switches to its own aligned allocator, while the system libceres
  # frees and allocates with plain malloc: matrices crossing the boundary
  # (GradientChecker's results, ceres::Covariance) were then freed with the
  # wrong allocator. glibc's and ASan's malloc are 16-byte aligned on x86_64,
  # which is all Eigen needs without -march flags.
  target_compile_definitions(splam_warnings INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
  target_link_options(splam_warnings INTERFACE -fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

# One folder = one library target = one responsibility. Dependencies point one way:
# factors <- solvers <- planning; factors <- frontend; factors <- datasets; viz uses all.
function(splam_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(splam_${name} ${ARG_SOURCES})
  add_library(splam::${name} ALIAS splam_${name})
  set_target_properties(splam_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(splam_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/splam>)
  target_link_libraries(splam_${name} PUBLIC ${ARG_PUBLIC_DEPS}
                        PRIVATE ${ARG_PRIVATE_DEPS} $<BUILD_INTERFACE:splam_warnings>)
  install(TARGETS splam_${name} EXPORT splamTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  file(GLOB headers ${PROJECT_SOURCE_DIR}/${name}/*.h)
  install(FILES ${headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/splam/${name})
endfunction()

foreach(dir factors datasets frontend solvers planning viz bin)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# Package export so that other projects can find_package(splam) and link splam::solvers.
include(CMakePackageConfigHelpers)
install(EXPORT splamTargets NAMESPACE splam:: FILE splamTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splam)
configure_package_config_file(cmake/splamConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/splamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splam)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/splamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/splamConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/splamConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/splam)

if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(SPLAM_FUZZ AND EXISTS ${PROJECT_SOURCE_DIR}/tests/fuzz/CMakeLists.txt)
  add_subdirectory(tests/fuzz)
endif()
if(BUILD_BENCHMARKS AND EXISTS ${PROJECT_SOURCE_DIR}/benchmarks/CMakeLists.txt)
  add_subdirectory(benchmarks)
endif()
