add_executable(solve_driver solve_driver.cc)
target_link_libraries(solve_driver PRIVATE splam::solvers splam::datasets splam_warnings)
target_compile_definitions(solve_driver PRIVATE SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(covariance_driver covariance_driver.cc)
target_link_libraries(covariance_driver PRIVATE splam::solvers splam::datasets splam_warnings)
target_compile_definitions(covariance_driver PRIVATE SPLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(latency_driver latency_driver.cc)
target_link_libraries(latency_driver PRIVATE splam::solvers splam::datasets splam_warnings)

find_package(benchmark REQUIRED)
add_executable(line_extraction_benchmark line_extraction_benchmark.cc)
target_link_libraries(line_extraction_benchmark PRIVATE splam::frontend splam::datasets
                      benchmark::benchmark splam_warnings)
