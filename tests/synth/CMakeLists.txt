add_executable(synth_tests booth_test.cpp corpus_test.cpp depth_sensor_test.cpp synth_test.cpp texture_test.cpp trajectory_test.cpp)
target_link_libraries(synth_tests PRIVATE keypose_synth GTest::gtest GTest::gtest_main)
target_compile_definitions(synth_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
                                               KEYPOSE_BINARY_DIR="${PROJECT_BINARY_DIR}")
gtest_discover_tests(synth_tests PROPERTIES LABELS sanitize ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" TIMEOUT 300 DISCOVERY_TIMEOUT 120)
kp_test_environment()
