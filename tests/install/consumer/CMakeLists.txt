# A tiny outside project that uses an installed RailLoMer through find_package.
cmake_minimum_required(VERSION 3.25)
project(raillomer_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(raillomer REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE raillomer::graph)
