add_executable(keypose_data_tests tod_test.cpp augment_test.cpp config_loader_test.cpp split_test.cpp)
target_link_libraries(keypose_data_tests PRIVATE keypose_data GTest::gtest GTest::gtest_main)
target_compile_definitions(keypose_data_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(keypose_data_tests PROPERTIES LABELS sanitize ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" TIMEOUT 300 DISCOVERY_TIMEOUT 120)

add_executable(keypose_model_tests batch_tensors_test.cpp densefusion_test.cpp model_loss_test.cpp evaluate_test.cpp familiarity_test.cpp find_test.cpp)
target_link_libraries(keypose_model_tests PRIVATE keypose_model GTest::gtest GTest::gtest_main)
target_compile_definitions(keypose_model_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(keypose_model_tests PROPERTIES LABELS sanitize ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}" TIMEOUT 300 DISCOVERY_TIMEOUT 120)

add_executable(keypose_training_tests training_test.cpp)
target_link_libraries(keypose_training_tests PRIVATE keypose_model GTest::gtest GTest::gtest_main)
target_compile_definitions(keypose_training_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
                                                           KEYPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The learning suite trains once in SetUpTestSuite: one CTest entry for the whole binary.
add_test(NAME keypose.training COMMAND keypose_training_tests)
set_tests_properties(keypose.training PROPERTIES TIMEOUT 1200)
kp_test_environment()
