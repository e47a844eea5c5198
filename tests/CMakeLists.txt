find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(engine)

# The command-line tool with no Vulkan driver at all: a clear message and exit code 1.
add_test(NAME cli.devices_without_vulkan_driver
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;devices"
                 "-DENV=VK_ICD_FILENAMES=/nonexistent/icd.json;VK_DRIVER_FILES=/nonexistent/icd.json"
                 "-DEXPECT=no Vulkan device.*mesa-vulkan-drivers" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.bench_without_vulkan_driver
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;bench;ops"
                 "-DENV=VK_ICD_FILENAMES=/nonexistent/icd.json;VK_DRIVER_FILES=/nonexistent/icd.json"
                 "-DEXPECT=no Vulkan device" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.unknown_device
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;--device;no-such-gpu;devices" "-DENV=KEYPOSE_X=1"
                 "-DEXPECT=no-such-gpu matches no Vulkan device" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.devices COMMAND keypose devices --json)
set_tests_properties(cli.devices PROPERTIES PASS_REGULAR_EXPRESSION "\"chosen\": 0")
add_test(NAME cli.bench_ops_small COMMAND keypose bench ops --channels 8 --height 24 --width 32 --reps 1 --json)
set_tests_properties(cli.bench_ops_small PROPERTIES PASS_REGULAR_EXPRESSION "percent_of_peak")
set_tests_properties(cli.devices_without_vulkan_driver cli.bench_without_vulkan_driver cli.unknown_device cli.devices
                     cli.bench_ops_small PROPERTIES TIMEOUT 120)
