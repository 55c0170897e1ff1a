# find_package(raillomer) from an outside project after `cmake --install`.
add_test(NAME install_find_package_consumer
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/scratch -P ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.cmake)
set_tests_properties(install_find_package_consumer PROPERTIES LABELS install TIMEOUT 600 RUN_SERIAL TRUE)
