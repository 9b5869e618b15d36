splam_add_test(frontend_data_association_test
  SOURCES data_association_test.cc
  LIBS splam::frontend)
splam_add_test(line_extraction_test SOURCES line_extraction_test.cc
               LIBS splam::frontend splam::datasets)
splam_add_test(segment_map_test SOURCES segment_map_test.cc LIBS splam::frontend)
