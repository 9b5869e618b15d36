splam_add_library(datasets
  SOURCES
    format.cc
    g2o_reader.cc
    g2o_writer.cc
    initial_guess.cc
    outliers.cc
    internal/text_parser.cc
    dlr_reader.cc
    line_world_simulator.cc
    mrclam_reader.cc
    point_world_simulator.cc
    roh_angulation_reader.cc
    target_scenario.cc
    tum_writer.cc
    victoria_park_reader.cc
  PUBLIC_DEPS splam::factors)
