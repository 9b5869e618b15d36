splam_add_test(smoother_test SOURCES smoother_test.cc LIBS splam::solvers)
