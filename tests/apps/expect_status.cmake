# Runs EXE with ARGS and fails unless it exits with STATUS and prints a
# message on stderr (containing MESSAGE, if given).
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL STATUS)
  message(FATAL_ERROR "'${EXE} ${ARGS}' exited ${rc}, expected ${STATUS}\n${out}\n${err}")
endif()
if(err STREQUAL "")
  message(FATAL_ERROR "'${EXE} ${ARGS}' exited ${rc} without a message on stderr")
endif()
if(DEFINED MESSAGE)
  string(FIND "${err}" "${MESSAGE}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "'${EXE} ${ARGS}': stderr lacks '${MESSAGE}':\n${err}")
  endif()
endif()
message(STATUS "exit ${rc}: ${err}")
