# Tests of the OLIS pipeline (pipeline/olis*), tag [pipeline][olis]. The inertial/GNSS data test
# stays in tests/io (test_inertial_gnss_data).
file(GLOB RAILLOMER_PIPELINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_olis*.cc)
raillomer_add_test(raillomer_pipeline_tests SOURCES ${RAILLOMER_PIPELINE_TESTS}
  DEPS raillomer::pipeline raillomer::sim raillomer::io raillomer::eval LABELS pipeline)
target_compile_definitions(raillomer_pipeline_tests PRIVATE RAILLOMER_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
