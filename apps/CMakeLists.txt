# The `keypose` command-line tool (one cmd_*.cpp per subcommand) and the pictures it draws (plot,
# learning and error curves, prediction overlays); the top of the arrows: it may use every module.
add_executable(keypose
  main.cpp
  board_file.cpp
  cmd_bench.cpp
  cmd_bench_data.cpp
  cmd_bench_find.cpp
  cmd_bench_model.cpp
  cmd_calibrate.cpp
  child_process.cpp
  child_steps.cpp
  cmd_ablate.cpp
  config_file.cpp
  cmd_data.cpp
  cmd_demo.cpp
  cmd_board.cpp
  error_curve_plot.cpp
  familiarity_report.cpp
  json_file.cpp
  keypoint_marks.cpp
  learning_curve.cpp
  plot.cpp
  prediction_overlay.cpp
  search_overlay.cpp
  cmd_devices.cpp
  cmd_eval.cpp
  cmd_export_onnx.cpp
  cmd_label.cpp
  cmd_label_export_bop.cpp
  cmd_model.cpp
  cmd_predict.cpp
  cmd_synth.cpp
  cmd_train.cpp
  mpi_job_launch.cpp
  progress.cpp
  report.cpp
  resources.cpp
  run_app.cpp
)
# Data-parallel training under mpirun or srun (KEYPOSE_MPI, see the top CMakeLists.txt).
if(KEYPOSE_MPI)
  target_sources(keypose PRIVATE mpi_job.cpp)
  target_link_libraries(keypose PRIVATE MPI::MPI_CXX)
else()
  target_sources(keypose PRIVATE mpi_job_none.cpp)
endif()
# The apps may use every module (DESIGN.md): the whole source root.
target_include_directories(keypose PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(keypose PRIVATE keypose_engine keypose_data keypose_model keypose_onnx keypose_synth keypose_labeling keypose_label_server CLI11::CLI11 nlohmann_json::nlohmann_json)
# The source tree, where apps/resources.cpp finds the configs and the sample when not installed.
target_compile_definitions(keypose PRIVATE KEYPOSE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The benchmarks alone, linked --as-needed so that only the engine's and the model's libraries
# are needed at run time (no OpenCV or codecs): the binary scripts/gpu-pack.sh carries to a GPU.
# Never MPI: it runs where only the Vulkan loader is carried.
add_executable(keypose-bench bench_main.cpp cmd_bench.cpp cmd_bench_model.cpp cmd_devices.cpp config_file.cpp mpi_job_launch.cpp
                             mpi_job_none.cpp run_app.cpp)
target_include_directories(keypose-bench PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(keypose-bench PRIVATE keypose_engine keypose_model CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_options(keypose-bench PRIVATE -Wl,--as-needed)
