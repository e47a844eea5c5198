# cmake -DCMD="prog;args" -DENV="A=1;B=2" -DEXPECT="regex" -P expect_failure.cmake
# Runs CMD with the environment additions, and passes when it exits non-zero (without a crash
# signal) and its stderr matches EXPECT: the tool reports a clear error instead of crashing.
set(env_args)
foreach(e ${ENV})
  list(APPEND env_args "${e}")
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E env ${env_args} ${CMD}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err TIMEOUT 60)
message(STATUS "exit: ${rc}\nstdout: ${out}\nstderr: ${err}")
if(rc EQUAL 0)
  message(FATAL_ERROR "expected a failure exit code, got 0")
endif()
if(NOT rc MATCHES "^[0-9]+$")
  message(FATAL_ERROR "the command did not exit normally: ${rc}")
endif()
if(NOT err MATCHES "${EXPECT}")
  message(FATAL_ERROR "stderr does not match '${EXPECT}'")
endif()
