add_executable(core_tests file_set_test.cpp folder_lock_test.cpp geometry_test.cpp json_yaml_test.cpp parallel_test.cpp)
target_link_libraries(core_tests PRIVATE keypose_core GTest::gtest GTest::gtest_main)
gtest_discover_tests(core_tests PROPERTIES LABELS sanitize ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" DISCOVERY_TIMEOUT 60)
kp_test_environment()
