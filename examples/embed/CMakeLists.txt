# A project that embeds splam: find the installed package, link splam::solvers.
cmake_minimum_required(VERSION 3.16)
project(splam_embed_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(splam 0.1 REQUIRED)
add_executable(embed_example main.cc)
target_link_libraries(embed_example PRIVATE splam::solvers)
