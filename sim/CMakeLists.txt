# sim: railway world and sensor models; emits the same messages as io/.
file(GLOB RAILLOMER_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(sim SOURCES ${RAILLOMER_SIM_SOURCES} PUBLIC_DEPS raillomer::io Eigen3::Eigen PRIVATE_DEPS yaml-cpp)
# Preset resolution: a preset name maps to <config dir>/scenarios/<name>.yaml (scenario.h).
target_compile_definitions(raillomer_sim PRIVATE RAILLOMER_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
