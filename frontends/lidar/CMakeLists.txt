# lidar: LiDAR front end (preprocessing, deskew, features, voxel grid, degeneracy; local map,
# correspondences, registration). nanoflann stays private: no public header includes it.
file(GLOB RAILLOMER_LIDAR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(lidar SOURCES ${RAILLOMER_LIDAR_SOURCES}
  PUBLIC_DEPS raillomer::io raillomer::graph raillomer::factors Eigen3::Eigen
  PRIVATE_DEPS nanoflann::nanoflann)
