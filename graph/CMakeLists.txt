# graph: states and manifolds, the Factor interface and its Ceres adapter, noise models, robust
# kernels, the Jacobian checker, values/graph/solve, sliding window and marginalization,
# registry and YAML composition.
file(GLOB RAILLOMER_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
raillomer_add_library(graph SOURCES ${RAILLOMER_GRAPH_SOURCES}
  PUBLIC_DEPS Eigen3::Eigen Ceres::ceres PRIVATE_DEPS yaml-cpp)
