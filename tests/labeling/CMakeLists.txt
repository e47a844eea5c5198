add_executable(labeling_tests bop_export_test.cpp labeling_test.cpp label_session_test.cpp)
target_link_libraries(labeling_tests PRIVATE keypose_labeling keypose_synth GTest::gtest GTest::gtest_main)
target_compile_definitions(labeling_tests PRIVATE KEYPOSE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")
# The suite renders one synthetic scan in SetUpTestSuite: one CTest entry for the binary.
add_test(NAME labeling COMMAND labeling_tests)
set_tests_properties(labeling PROPERTIES TIMEOUT 900 LABELS sanitize)
kp_test_environment()
