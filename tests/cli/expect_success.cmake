# cmake -DCMD="prog;args" [-DEXPECT="regex"] [-DENV="A=1;B=2"] -P expect_success.cmake
# Passes only when CMD exits 0 and, given EXPECT, its stdout or stderr matches it: the test itself
# checks both (CTest's PASS_REGULAR_EXPRESSION ignores the exit code, and is never used here).
# A command that prints the expected text and then fails, crashes or is killed fails the test
# (tests/cli/harness_self_test.sh shows it).
set(env_args)
foreach(e ${ENV})
  list(APPEND env_args "${e}")
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E env ${env_args} ${CMD}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
include(${CMAKE_CURRENT_LIST_DIR}/stderr_tail.cmake)
kp_stderr_tail("${err}" tail)
if(NOT rc STREQUAL "0")
  message(FATAL_ERROR "the command exited with ${rc}\nstdout (tail):\n${out}\nstderr (tail):\n${tail}")
endif()
message(STATUS "exit: 0\nstdout:\n${out}\nstderr (tail):\n${tail}")
if(DEFINED EXPECT AND NOT EXPECT STREQUAL "")
  if(NOT out MATCHES "${EXPECT}" AND NOT err MATCHES "${EXPECT}")
    message(FATAL_ERROR "the command exited 0, but neither its stdout nor its stderr matches '${EXPECT}'")
  endif()
  message(STATUS "output matches '${EXPECT}'")
endif()
