add_executable(keypose
  main.cpp
  cmd_bench.cpp
  cmd_bench_data.cpp
  cmd_data.cpp
  cmd_devices.cpp
  cmd_eval.cpp
  cmd_label.cpp
  cmd_model.cpp
  cmd_predict.cpp
  cmd_synth.cpp
  cmd_train.cpp
  progress.cpp
  report.cpp
)
target_link_libraries(keypose PRIVATE keypose_engine keypose_data keypose_model keypose_synth keypose_labeling CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(keypose PRIVATE KEYPOSE_SAMPLE_DATA="${PROJECT_SOURCE_DIR}/tests/data/tod_sample")
