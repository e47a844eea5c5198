add_executable(engine_tests
  test_util.cpp
  fp32_bound.cpp
  shader_log.cpp
  autograd_test.cpp
  batchnorm_test.cpp
  collective_test.cpp
  conv2d_test.cpp
  errors_test.cpp
  geometry_ops_test.cpp
  gpu_checks_test.cpp
  op_table_test.cpp
  optim_test.cpp
  peak_test.cpp
  pointwise_test.cpp
  tensor_test.cpp
  training_test.cpp
)
target_link_libraries(engine_tests PRIVATE keypose_engine_ref GTest::gtest GTest::gtest_main)
set(KP_SHADER_LOG ${CMAKE_CURRENT_BINARY_DIR}/shader_log)
target_compile_definitions(engine_tests PRIVATE KEYPOSE_SHADER_LOG="${KP_SHADER_LOG}")
# One CTest entry per test, so that CTest runs them in parallel and a failure names its test.
# Each logs the shaders it dispatched; engine.every_shader_is_dispatched reads the logs after them all.
gtest_discover_tests(engine_tests PROPERTIES
  ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" FIXTURES_REQUIRED engine_shader_log TIMEOUT 600 DISCOVERY_TIMEOUT 120)
# The convolution and batch-norm suites again without shaderInt64: the 32-bit kernels that
# devices without 64-bit integers run (lavapipe and most GPUs take the *_wide ones).
add_executable(engine_tests_32bit test_util.cpp fp32_bound.cpp shader_log.cpp batchnorm_test.cpp conv2d_test.cpp)
target_link_libraries(engine_tests_32bit PRIVATE keypose_engine_ref GTest::gtest GTest::gtest_main)
target_compile_definitions(engine_tests_32bit PRIVATE KEYPOSE_SHADER_LOG="${KP_SHADER_LOG}" KEYPOSE_TEST_WITHOUT_INT64)
gtest_discover_tests(engine_tests_32bit TEST_PREFIX "int32." PROPERTIES
  ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" FIXTURES_REQUIRED engine_shader_log TIMEOUT 600 DISCOVERY_TIMEOUT 120)
add_test(NAME engine.shader_log_reset COMMAND ${CMAKE_COMMAND} -E rm -rf ${KP_SHADER_LOG})
set_tests_properties(engine.shader_log_reset PROPERTIES FIXTURES_SETUP engine_shader_log)
add_test(NAME engine.every_shader_is_dispatched
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-shader-use.sh ${KP_SHADER_LOG} ${PROJECT_SOURCE_DIR}/shaders
                 $<TARGET_FILE:engine_tests> $<TARGET_FILE:engine_tests_32bit>)
set_tests_properties(engine.every_shader_is_dispatched PROPERTIES FIXTURES_CLEANUP engine_shader_log SKIP_RETURN_CODE 77)

# What lavapipe forgives and a GPU does not (issue 34). The whole suite again in one process with
# the race check (barrier-free runs recorded in reverse, pushed addresses checked against the
# declared accesses) and device memory unmapped (every upload and download through staging).
# Mutations, by hand (BENCHMARKS.md, "GPU"): one input dropped from the elementwise ops' accesses
# fails 72 tests, each naming its op (mul, leaky_relu, scale, axpby, add); the output declared as
# read fails 3 (Tape.GradientsOfAGraphMatchFiniteDifferences, ShapeFunctions.GradientsThroughTheTape,
# DiscreteMemory...); Stream::barrier() a no-op fails 20 and then crashes in Adam (lavapipe reads
# an index written too late). Without the check all three pass all 306.
add_test(NAME engine.race_and_discrete COMMAND engine_tests)
set_tests_properties(engine.race_and_discrete PROPERTIES TIMEOUT 600
  ENVIRONMENT "KEYPOSE_RACE_CHECK=1;KEYPOSE_DISCRETE_MEMORY=1" ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}")
# The injected faults (engine/fault_injection.h), one process each.
foreach(fault "device_lost;DeviceLost;vkQueueSubmit=VK_ERROR_DEVICE_LOST@3"
              "timeout;Timeout;vkWaitForFences=VK_TIMEOUT@2"
              "out_of_memory;OutOfDeviceMemory;vkAllocateMemory=VK_ERROR_OUT_OF_DEVICE_MEMORY@2,vkAllocateMemory=VK_ERROR_OUT_OF_DEVICE_MEMORY@4+")
  list(GET fault 0 name)
  list(GET fault 1 test)
  list(GET fault 2 inject)
  add_test(NAME engine.fault_${name} COMMAND engine_tests --gtest_filter=Faults.${test}*)
  set_tests_properties(engine.fault_${name} PROPERTIES TIMEOUT 120
    ENVIRONMENT "KEYPOSE_INJECT_VK=${inject}" ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}"
    FAIL_REGULAR_EXPRESSION "SKIPPED|Running 0 tests")
endforeach()
add_test(NAME engine.validation COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/validation.sh $<TARGET_FILE:engine_tests>)
set_tests_properties(engine.validation PROPERTIES TIMEOUT 900 ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}")
