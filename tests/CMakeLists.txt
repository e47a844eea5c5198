find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(engine)
add_subdirectory(keypose)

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
add_test(NAME cli.data_inspect COMMAND keypose data inspect ${PROJECT_SOURCE_DIR}/tests/data/tod_sample --json
         --show ${CMAKE_CURRENT_BINARY_DIR}/inspect.png)
set_tests_properties(cli.data_inspect PROPERTIES PASS_REGULAR_EXPRESSION "\"frame_count\": 3")
add_test(NAME cli.data_inspect_empty_folder
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;data;inspect;${CMAKE_CURRENT_SOURCE_DIR}/cli" "-DENV=KEYPOSE_X=1"
                 "-DEXPECT=no TOD sequences found" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.bench_data COMMAND keypose bench data --batch 8 --batches 2 --json)
set_tests_properties(cli.bench_data PROPERTIES PASS_REGULAR_EXPRESSION "samples_per_s")
add_test(NAME cli.devices COMMAND keypose devices --json)
set_tests_properties(cli.devices PROPERTIES PASS_REGULAR_EXPRESSION "\"chosen\": 0")
add_test(NAME cli.bench_ops_small COMMAND keypose bench ops --channels 8 --height 24 --width 32 --reps 1 --json)
set_tests_properties(cli.bench_ops_small PROPERTIES PASS_REGULAR_EXPRESSION "percent_of_peak")
set_tests_properties(cli.devices_without_vulkan_driver cli.bench_without_vulkan_driver cli.unknown_device cli.devices
                     cli.bench_ops_small cli.data_inspect cli.data_inspect_empty_folder cli.bench_data PROPERTIES TIMEOUT 120)
