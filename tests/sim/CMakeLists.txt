# Tests of the railway simulator (sim/), tag [sim].
raillomer_add_test(raillomer_sim_tests
  SOURCES test_track.cc test_speed_profile.cc test_imu_consistency.cc test_sensors.cc
          test_scenario_yaml.cc test_determinism.cc test_preview.cc sim_test_util.h
  DEPS raillomer::sim raillomer::io
  LABELS sim)
