cmake_minimum_required(VERSION 3.25)
project(raillomer VERSION 0.1.0 LANGUAGES CXX)

# Release by default: everything timed is built Release; Debug is opt-in.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(RAILLOMER_CCACHE ccache)
if(RAILLOMER_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${RAILLOMER_CCACHE})
endif()

option(RAILLOMER_BUILD_TESTS "Build the Catch2 test suite" ON)
option(RAILLOMER_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RAILLOMER_BUILD_EXAMPLES "Build the examples and the raillomer command line" ON)
set(RAILLOMER_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of real recordings read by the data tests (skipped when absent)")

# Warnings: -Wall -Wextra, kept clean. Third-party headers are SYSTEM includes.
add_library(raillomer_warnings INTERFACE)
target_compile_options(raillomer_warnings INTERFACE -Wall -Wextra -Wpedantic)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
if(NOT "SuiteSparse" IN_LIST CERES_COMPILED_COMPONENTS)
  message(FATAL_ERROR "Ceres was built without SuiteSparse; SPARSE_NORMAL_CHOLESKY needs it")
endif()
find_package(yaml-cpp REQUIRED)

# PCL (LiDAR front end: k-d tree baseline, voxel filter, registration baselines), OpenCV (camera
# simulation image files, vision front end) and nanoflann (local-map k-NN). Wrapped in interface
# targets so their include folders are SYSTEM (no warnings from them) and only the modules that
# need them pay their compile cost.
# Debian 12's VTK (pulled in by PCL's io component) names MPI::MPI_C in its link interface
# without finding MPI itself: find it first, or generation fails for any target linking PCL.
enable_language(C)
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree io filters registration)
add_library(raillomer_pcl INTERFACE)
target_include_directories(raillomer_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(raillomer_pcl INTERFACE ${PCL_LIBRARIES})
add_library(raillomer::pcl ALIAS raillomer_pcl)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs video)
add_library(raillomer_opencv INTERFACE)
target_include_directories(raillomer_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(raillomer_opencv INTERFACE ${OpenCV_LIBS})
add_library(raillomer::opencv ALIAS raillomer_opencv)
find_package(nanoflann REQUIRED)

# Heap allocator of the executables. The window solve builds a fresh Ceres problem per LiDAR frame
# (thousands of small allocations); glibc's malloc spent ~9 % of an OLIS run in malloc/free, and
# gperftools' thread-caching allocator cuts the whole per-scan time by 15-20 %
# (benchmarks/RESULTS.md, "OLIS speed"). Libraries do not link it: a user's program keeps its own.
set(RAILLOMER_ALLOCATOR "tcmalloc" CACHE STRING "Allocator linked into the executables: tcmalloc | system")
set_property(CACHE RAILLOMER_ALLOCATOR PROPERTY STRINGS tcmalloc system)
add_library(raillomer_allocator INTERFACE)
if(RAILLOMER_ALLOCATOR STREQUAL "tcmalloc")
  find_library(RAILLOMER_TCMALLOC_LIBRARY NAMES tcmalloc_minimal)
  if(NOT RAILLOMER_TCMALLOC_LIBRARY)
    message(FATAL_ERROR "RAILLOMER_ALLOCATOR=tcmalloc needs libtcmalloc_minimal (Debian: libgoogle-perftools-dev), "
                        "or configure with -DRAILLOMER_ALLOCATOR=system")
  endif()
  target_link_libraries(raillomer_allocator INTERFACE ${RAILLOMER_TCMALLOC_LIBRARY})
elseif(NOT RAILLOMER_ALLOCATOR STREQUAL "system")
  message(FATAL_ERROR "RAILLOMER_ALLOCATOR must be tcmalloc or system, got '${RAILLOMER_ALLOCATOR}'")
endif()

include(GNUInstallDirs)
include(cmake/RaillomerHelpers.cmake)

add_subdirectory(graph)
add_subdirectory(factors)
add_subdirectory(io)
add_subdirectory(sim)
add_subdirectory(frontends)
add_subdirectory(pipeline)

if(RAILLOMER_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(RAILLOMER_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  add_subdirectory(tests)
endif()

if(RAILLOMER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()

# Installable package: find_package(raillomer) then link raillomer::graph, ...
include(CMakePackageConfigHelpers)
install(EXPORT raillomerTargets NAMESPACE raillomer:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/raillomer)
configure_package_config_file(cmake/raillomerConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/raillomerConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/raillomer)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/raillomerConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/raillomerConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/raillomerConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/raillomer)
