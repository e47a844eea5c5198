# libFuzzer targets, one per reader a user hands a file to; scripts/fuzz.sh runs them for a time.
# Each is also a test (label "fuzz") that runs its seeds and the kept regression inputs once, so
# a fixed finding stays fixed. Only in the KEYPOSE_FUZZ build (clang, ASan + UBSan).
set(KP_FUZZ_TARGETS
    tod_frame:keypose_data
    tod_data_params:keypose_data
    train_config:keypose_data
    board_yaml:keypose_tags
    clicks_json:keypose_labeling
    depth_camera_json:keypose_labeling
    safetensors:keypose_model
    model_json:keypose_model
    cad_obj:keypose_data
    tuning_cache:keypose_engine
    image:keypose_data
    detect_report:keypose_labeling
    triangulate_report:keypose_labeling
    label_request:keypose_labeling)
add_custom_target(fuzz_targets)
foreach(entry ${KP_FUZZ_TARGETS})
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 library)
  add_executable(fuzz_${name} ${name}.cpp)
  add_dependencies(fuzz_targets fuzz_${name})
  target_link_libraries(fuzz_${name} PRIVATE ${library})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  add_test(NAME fuzz.${name}
           COMMAND fuzz_${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${name}
                   ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS "fuzz;sanitize" TIMEOUT 120)
endforeach()
