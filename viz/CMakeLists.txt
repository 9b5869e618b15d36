# viz: SVG pictures and JSON summaries. Depends on factors only (the data
# model in factors/graph.h); callers pass estimates and covariances in.
splam_add_library(viz
  SOURCES svg.cc map_svg.cc json.cc plot.cc line_map_svg.cc
  PUBLIC_DEPS splam::factors)
