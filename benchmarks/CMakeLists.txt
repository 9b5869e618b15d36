add_executable(solve_driver solve_driver.cc)
target_link_libraries(solve_driver PRIVATE splam::solvers splam::datasets splam_warnings)
target_compile_definitions(solve_driver PRIVATE SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(covariance_driver covariance_driver.cc)
target_link_libraries(covariance_driver PRIVATE splam::solvers splam::datasets splam_warnings)
target_compile_definitions(covariance_driver PRIVATE SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(latency_driver latency_driver.cc)
target_link_libraries(latency_driver PRIVATE splam::solvers splam::datasets splam_warnings)

add_executable(outlier_driver outlier_driver.cc)
target_link_libraries(outlier_driver PRIVATE splam::solvers splam::datasets splam_warnings)
target_compile_definitions(outlier_driver PRIVATE SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(planning_benchmark planning_benchmark.cc)
target_link_libraries(planning_benchmark PRIVATE splam::planning_mission splam_warnings)

add_executable(uav_eif_nees_driver uav_eif_nees_driver.cc)
target_link_libraries(uav_eif_nees_driver PRIVATE splam::solvers splam_warnings)
add_executable(uav_eif_pointing_driver uav_eif_pointing_driver.cc)
target_link_libraries(uav_eif_pointing_driver PRIVATE splam::solvers splam_warnings)

add_executable(active_planning_driver active_planning_driver.cc)
target_link_libraries(active_planning_driver PRIVATE splam::planning_active splam_warnings)

find_package(benchmark REQUIRED)
add_executable(line_extraction_benchmark line_extraction_benchmark.cc)
target_link_libraries(line_extraction_benchmark PRIVATE splam::frontend splam::datasets
                      benchmark::benchmark splam_warnings)

add_executable(scan_matcher_benchmark scan_matcher_benchmark.cc)
target_link_libraries(scan_matcher_benchmark PRIVATE splam::frontend splam::datasets
                      benchmark::benchmark splam_warnings)
