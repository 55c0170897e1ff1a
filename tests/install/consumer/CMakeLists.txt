# A tiny outside project that uses an installed RailLoMer through find_package: it links every
# exported library, so the package must define all of their link dependencies.
cmake_minimum_required(VERSION 3.25)
project(raillomer_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(raillomer REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE raillomer::graph raillomer::factors raillomer::io raillomer::eval
                                       raillomer::lidar raillomer::rail raillomer::sim raillomer::pipeline)
# The shipped OLIS configuration of the source tree this package was built from.
target_compile_definitions(consumer PRIVATE
  RAILLOMER_OLIS_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/../../../config/olis.yaml")
