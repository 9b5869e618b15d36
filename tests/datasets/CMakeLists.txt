splam_add_test(g2o_reader_test SOURCES g2o_reader_test.cc LIBS splam::datasets)
splam_add_test(victoria_park_reader_test SOURCES victoria_park_reader_test.cc
               LIBS splam::datasets)
splam_add_test(format_test SOURCES format_test.cc LIBS splam::datasets)
splam_add_test(initial_guess_test SOURCES initial_guess_test.cc
               LIBS splam::datasets)
splam_add_test(g2o_writer_test SOURCES g2o_writer_test.cc LIBS splam::datasets)
splam_add_test(tum_writer_test SOURCES tum_writer_test.cc LIBS splam::datasets)
splam_add_test(point_world_simulator_test SOURCES point_world_simulator_test.cc LIBS splam::datasets splam::solvers)
splam_add_test(outliers_test SOURCES outliers_test.cc LIBS splam::datasets)
splam_add_test(roh_angulation_reader_test SOURCES roh_angulation_reader_test.cc LIBS splam::datasets)
splam_add_test(mrclam_reader_test SOURCES mrclam_reader_test.cc
               LIBS splam::datasets GTest::gmock)
splam_add_test(line_world_simulator_test SOURCES line_world_simulator_test.cc
               LIBS splam::datasets)
splam_add_test(dlr_reader_test SOURCES dlr_reader_test.cc
               LIBS splam::datasets splam::solvers GTest::gmock)
splam_add_test(world_test SOURCES world_test.cc LIBS splam::datasets)
splam_add_test(laser_simulator_test SOURCES laser_simulator_test.cc LIBS splam::datasets)
splam_add_test(laser_log_reader_test SOURCES laser_log_reader_test.cc LIBS splam::datasets)
