# Runs the raillomer command line once and checks its exit status and output.
# Variables: EXE, ARGS (the arguments joined by '|'), EXPECT_RC, and optionally STDOUT_REGEX /
# STDERR_REGEX.
string(REPLACE "|" ";" ARGS "${ARGS}")
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc STREQUAL EXPECT_RC)
  message(FATAL_ERROR "raillomer ${ARGS}: exit status ${rc}, expected ${EXPECT_RC}\nstdout:\n${out}\nstderr:\n${err}")
endif()
if(DEFINED STDOUT_REGEX AND NOT out MATCHES "${STDOUT_REGEX}")
  message(FATAL_ERROR "raillomer ${ARGS}: stdout does not match '${STDOUT_REGEX}':\n${out}")
endif()
if(DEFINED STDERR_REGEX AND NOT err MATCHES "${STDERR_REGEX}")
  message(FATAL_ERROR "raillomer ${ARGS}: stderr does not match '${STDERR_REGEX}':\n${err}")
endif()
