# LiDAR front end tests. Every test_*.cc except test_data_*.cc goes into one Catch2 executable
# (one link for the whole front end); each test_data_*.cc (reads ../shared/data, skipped when
# absent) is its own data-test executable.
file(GLOB RAILLOMER_LIDAR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cc)
file(GLOB RAILLOMER_LIDAR_DATA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_data_*.cc)
if(RAILLOMER_LIDAR_DATA_TEST_SOURCES)
  list(REMOVE_ITEM RAILLOMER_LIDAR_TEST_SOURCES ${RAILLOMER_LIDAR_DATA_TEST_SOURCES})
endif()
if(RAILLOMER_LIDAR_TEST_SOURCES)
  # raillomer::sim: test_features_sim.cc runs the front end on simulated Livox frames.
  raillomer_add_test(raillomer_lidar_tests SOURCES ${RAILLOMER_LIDAR_TEST_SOURCES}
    DEPS raillomer::lidar raillomer::pcl raillomer::sim LABELS lidar)
  target_include_directories(raillomer_lidar_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endif()
foreach(src ${RAILLOMER_LIDAR_DATA_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  raillomer_add_data_test(lidar_${name} SOURCES ${src} DEPS raillomer::lidar raillomer::pcl LABELS lidar)
  target_include_directories(lidar_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()
