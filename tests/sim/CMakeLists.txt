# Tests of the railway simulator (sim/), tag [sim].
raillomer_add_test(raillomer_sim_tests
  SOURCES test_track.cc test_speed_profile.cc test_imu_consistency.cc test_sensors.cc
          test_scenario_yaml.cc test_determinism.cc test_preview.cc sim_test_util.h
  DEPS raillomer::sim raillomer::io
  LABELS sim)

# Simulator part 2 (scene, LiDAR, camera): one executable per component, added when present.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_scene.cc)
  raillomer_add_test(raillomer_sim_scene_tests SOURCES test_scene.cc sim_test_util.h
    DEPS raillomer::sim raillomer::io LABELS sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_lidar_model.cc)
  raillomer_add_test(raillomer_sim_lidar_tests SOURCES test_lidar_model.cc sim_test_util.h
    DEPS raillomer::sim raillomer::io LABELS sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_model.cc)
  file(GLOB RAILLOMER_SIM_CAMERA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_*.cc
       ${CMAKE_CURRENT_SOURCE_DIR}/test_lidar_camera_*.cc)
  raillomer_add_test(raillomer_sim_camera_tests SOURCES ${RAILLOMER_SIM_CAMERA_TESTS} sim_test_util.h
    DEPS raillomer::sim raillomer::io raillomer::opencv LABELS sim)
endif()
