add_executable(keypose_data_tests tod_test.cpp augment_test.cpp config_loader_test.cpp)
target_link_libraries(keypose_data_tests PRIVATE keypose_data GTest::gtest GTest::gtest_main)
target_compile_definitions(keypose_data_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(keypose_data_tests PROPERTIES TIMEOUT 300 DISCOVERY_TIMEOUT 120)

add_executable(keypose_model_tests batch_tensors_test.cpp)
target_link_libraries(keypose_model_tests PRIVATE keypose_model GTest::gtest GTest::gtest_main)
target_compile_definitions(keypose_model_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(keypose_model_tests PROPERTIES TIMEOUT 300 DISCOVERY_TIMEOUT 120)
