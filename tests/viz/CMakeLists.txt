splam_add_test(viz_svg_test SOURCES svg_test.cc LIBS splam::viz)
splam_add_test(viz_map_svg_test SOURCES map_svg_test.cc LIBS splam::viz)
splam_add_test(viz_json_test SOURCES json_test.cc LIBS splam::viz)
splam_add_test(viz_line_map_svg_test SOURCES line_map_svg_test.cc LIBS splam::viz)
