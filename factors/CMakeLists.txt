# factors: one residual of the paper per header/source pair; depends on graph only.
file(GLOB RAILLOMER_FACTORS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(factors SOURCES ${RAILLOMER_FACTORS_SOURCES} PUBLIC_DEPS raillomer::graph)
