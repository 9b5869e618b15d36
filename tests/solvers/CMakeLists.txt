splam_add_test(smoother_test SOURCES smoother_test.cc LIBS splam::solvers)
splam_add_test(real_data_test SOURCES real_data_test.cc LIBS splam::solvers splam::datasets)
splam_add_test(marginalization_test SOURCES marginalization_test.cc LIBS splam::solvers)
splam_add_test(known_issues_test SOURCES known_issues_test.cc LIBS splam::solvers splam::datasets)
