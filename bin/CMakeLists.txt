add_executable(splam splam_main.cc solve_command.cc consistency_command.cc
               targets_command.cc
               compare_command.cc
               active_command.cc
               lines_command.cc
               flag_check.cc)
target_include_directories(splam PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(splam PRIVATE splam::solvers splam::datasets splam::viz
                      splam::planning_mission splam::planning_active
                      gflags splam_warnings)
set_target_properties(splam PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS splam EXPORT splamTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
