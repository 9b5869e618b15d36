splam_add_test(frontend_data_association_test
  SOURCES data_association_test.cc
  LIBS splam::frontend)
