# The `raillomer` command line: exit statuses and messages of its sub-commands (tag cli).
if(NOT TARGET raillomer)
  return()
endif()

# raillomer_cli_test(NAME RC ARGS... [STDOUT regex] [STDERR regex])
function(raillomer_cli_test name rc)
  cmake_parse_arguments(T "" "STDOUT;STDERR" "ARGS" ${ARGN})
  # The arguments travel as one '|'-joined string: a ;-list would be split again by add_test.
  string(REPLACE ";" "|" args "${T_ARGS}")
  set(defs -DEXE=$<TARGET_FILE:raillomer> "-DARGS=${args}" -DEXPECT_RC=${rc})
  if(T_STDOUT)
    list(APPEND defs "-DSTDOUT_REGEX=${T_STDOUT}")
  endif()
  if(T_STDERR)
    list(APPEND defs "-DSTDERR_REGEX=${T_STDERR}")
  endif()
  add_test(NAME cli_${name} COMMAND ${CMAKE_COMMAND} ${defs} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS cli)
endfunction()

set(config ${PROJECT_SOURCE_DIR}/config/olis.yaml)
raillomer_cli_test(help 0 ARGS help STDOUT "check-registration.*evaluate.*run.*simulate")
raillomer_cli_test(unknown_command 2 ARGS frobnicate STDERR "unknown command 'frobnicate'")
raillomer_cli_test(run_needs_arguments 2 ARGS run STDERR "need --config, --out and exactly one of --data / --sim")
raillomer_cli_test(check_registration_needs_arguments 2 ARGS check-registration --sim sim-test-straight
                   STDERR "need --config and --sim")
raillomer_cli_test(check_registration_bad_band 2 ARGS check-registration --config ${config} --sim sim-test-straight
                   --band 0 STDERR "--band '0' is not a number > 0")
raillomer_cli_test(check_registration_missing_config 1 ARGS check-registration --config /nonexistent/olis.yaml
                   --sim sim-test-straight STDERR "/nonexistent/olis.yaml")
raillomer_cli_test(check_registration_unknown_scenario 1 ARGS check-registration --config ${config}
                   --sim no-such-scenario STDERR "no-such-scenario")
# 8 s of sim-test-straight: the map is ready after 5 m (~5.2 s); every registration from the truth
# succeeds (the all row: frames, then 100.0 %).
raillomer_cli_test(check_registration_short 0 ARGS check-registration --config ${config} --sim sim-test-straight
                   --duration 8 STDOUT "\nall +[0-9]+ +100\\.0 ")
