# pipeline: estimators that consume sensor messages (io) and run factor graphs (graph, factors):
# the inertial/GNSS sliding window (inertial_gnss*) and OLIS (olis*, LiDAR + IMU + odometer +
# rail plane, which needs the LiDAR and rail front ends), and the front-end check against the
# simulator's ground truth (registration_check, which needs sim).
file(GLOB RAILLOMER_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(pipeline SOURCES ${RAILLOMER_PIPELINE_SOURCES}
  PUBLIC_DEPS raillomer::graph raillomer::factors raillomer::io raillomer::lidar raillomer::rail raillomer::sim Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp raillomer::eval)
