# io: dataset folder format (PCD LiDAR frames, PNG images via OpenCV imgcodecs, private), real-data
# readers, TUM trajectories, geodesy. Knows nothing of graph/.
# GeographicLib: Debian ships no CMake config file, only a find module in a non-default folder,
# so look for the header and library directly.
find_path(RAILLOMER_GEOGRAPHICLIB_INCLUDE_DIR GeographicLib/LocalCartesian.hpp REQUIRED)
find_library(RAILLOMER_GEOGRAPHICLIB_LIBRARY NAMES GeographicLib REQUIRED)

file(GLOB RAILLOMER_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(io SOURCES ${RAILLOMER_IO_SOURCES}
  PUBLIC_DEPS Eigen3::Eigen PRIVATE_DEPS yaml-cpp ${RAILLOMER_GEOGRAPHICLIB_LIBRARY}
  # OpenCV's own imported targets rather than raillomer::opencv: the top-level interface target is
  # in no install export set, so install(EXPORT) refuses it even as a PRIVATE dependency of this
  # static library; imported targets are exported by name (their include folders are SYSTEM).
  opencv_core opencv_imgcodecs)
target_include_directories(raillomer_io SYSTEM PRIVATE ${RAILLOMER_GEOGRAPHICLIB_INCLUDE_DIR})

# eval: trajectory association, Umeyama alignment, ATE/RPE, gnuplot error plots.
file(GLOB RAILLOMER_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/eval/*.cc)
if(RAILLOMER_EVAL_SOURCES)
  raillomer_add_library(eval SOURCES ${RAILLOMER_EVAL_SOURCES} PUBLIC_DEPS raillomer::io Eigen3::Eigen)
endif()
