# Tests of the rail-track plane extractor (frontends/rail), tag [rail].
raillomer_add_test(raillomer_rail_tests
  SOURCES test_rail_extractor.cc synthetic_track.h
  DEPS raillomer::rail raillomer::io
  LABELS rail)

# On simulated frames: needs the simulator's scene and LiDAR model (sim/src/scene*.cc, lidar_model*.cc).
file(GLOB RAILLOMER_RAIL_SIM_SCENE ${PROJECT_SOURCE_DIR}/sim/src/scene*.cc)
file(GLOB RAILLOMER_RAIL_SIM_LIDAR ${PROJECT_SOURCE_DIR}/sim/src/lidar_model*.cc)
if(RAILLOMER_RAIL_SIM_SCENE AND RAILLOMER_RAIL_SIM_LIDAR AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/test_rail_sim.cc)
  raillomer_add_test(raillomer_rail_sim_tests
    SOURCES test_rail_sim.cc
    DEPS raillomer::rail raillomer::sim raillomer::io
    LABELS rail)
  target_include_directories(raillomer_rail_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim)
endif()
