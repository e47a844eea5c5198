add_executable(engine_tests
  test_util.cpp
  autograd_test.cpp
  batchnorm_test.cpp
  conv2d_test.cpp
  errors_test.cpp
  geometry_ops_test.cpp
  optim_test.cpp
  pointwise_test.cpp
  tensor_test.cpp
  training_test.cpp
)
target_link_libraries(engine_tests PRIVATE keypose_engine_ref GTest::gtest GTest::gtest_main)
# One CTest entry per test, so that CTest runs them in parallel and a failure names its test.
gtest_discover_tests(engine_tests PROPERTIES ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" TIMEOUT 600 DISCOVERY_TIMEOUT 120)
kp_test_environment()
