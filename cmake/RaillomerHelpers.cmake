# raillomer_add_library(NAME SOURCES ... DEPS ...)
# Creates raillomer_<NAME> with alias raillomer::<NAME>; headers live in <module>/include.
function(raillomer_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(raillomer_${name} ${ARG_SOURCES})
  add_library(raillomer::${name} ALIAS raillomer_${name})
  set_target_properties(raillomer_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME raillomer_${name})
  target_include_directories(raillomer_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(raillomer_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS}
    $<BUILD_INTERFACE:raillomer_warnings>)
  install(TARGETS raillomer_${name} EXPORT raillomerTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# raillomer_add_test(NAME SOURCES ... DEPS ...): one Catch2 executable, each TEST_CASE a ctest entry.
function(raillomer_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} raillomer_test_main raillomer_warnings)
  catch_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" SKIP_RETURN_CODE 77
    ENVIRONMENT "RAILLOMER_SHARED_DATA=${RAILLOMER_SHARED_DATA}")
endfunction()

# raillomer_add_data_test(NAME SOURCES ... DEPS ...): tests on ../shared/data. Its main()
# returns 77 (ctest: skipped) with a message when the data folder is absent.
function(raillomer_add_data_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} raillomer_data_test_main raillomer_warnings)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "data;${ARG_LABELS}" SKIP_RETURN_CODE 77
    ENVIRONMENT "RAILLOMER_SHARED_DATA=${RAILLOMER_SHARED_DATA}")
endfunction()
