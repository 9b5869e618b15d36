splam_add_test(eets_test SOURCES eets_test.cc LIBS splam::planning)
splam_add_test(target_planning_test SOURCES target_planning_test.cc LIBS splam::planning)
splam_add_test(target_mission_test SOURCES target_mission_test.cc LIBS splam::planning_mission)
