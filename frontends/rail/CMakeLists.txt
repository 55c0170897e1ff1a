# rail: rail-track plane extraction from LiDAR frames (paper IV-B), the rail-plane factor's measurement.
file(GLOB RAILLOMER_RAIL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(rail SOURCES ${RAILLOMER_RAIL_SOURCES} PUBLIC_DEPS raillomer::io Eigen3::Eigen)
