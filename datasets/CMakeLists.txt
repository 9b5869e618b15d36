splam_add_library(datasets
  SOURCES
    format.cc
    g2o_reader.cc
    g2o_writer.cc
    initial_guess.cc
    internal/text_parser.cc
    laser_log_reader.cc
    laser_simulator.cc
    point_world_simulator.cc
    tum_writer.cc
    victoria_park_reader.cc
    world.cc
  PUBLIC_DEPS splam::factors)
