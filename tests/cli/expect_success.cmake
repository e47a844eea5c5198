# cmake -DCMD="prog;args" -P expect_success.cmake
# Runs CMD and passes its output on only when it exits 0: with the test's PASS_REGULAR_EXPRESSION
# (which alone ignores the exit code) a command that prints its summary and then fails or crashes
# fails the test, because its output never reaches CTest.
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  include(${CMAKE_CURRENT_LIST_DIR}/stderr_tail.cmake)
  kp_stderr_tail("${err}" tail)
  string(MAKE_C_IDENTIFIER "${tail}" masked)  # the error text, unable to match the pass expression
  message(FATAL_ERROR "the command exited with ${rc} (output withheld); its stderr as an identifier: ${masked}")
endif()
message(STATUS "exit: 0\nstdout:\n${out}\nstderr:\n${err}")
