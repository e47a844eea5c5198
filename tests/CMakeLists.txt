# The test suites, one folder per module, run by CTest on lavapipe (or $KEYPOSE_DEVICE); the CLI,
# demo and structure checks are here.
find_package(GTest REQUIRED)
include(GoogleTest)
# Tests may include every module and the shared test helpers (tests/...).
include_directories(${PROJECT_SOURCE_DIR})

# Every test uses the build's own cache folder (pipelines, kernel tuning), never the user's
# ~/.cache/keypose: a test run neither reads a user's results nor leaves its own there.
set(KP_TEST_CACHE "KEYPOSE_CACHE_DIR=set:${PROJECT_BINARY_DIR}/test_cache")
# Gives every test added so far in the calling folder that cache (gtest_discover_tests' tests
# take it through their PROPERTIES); each tests/ CMakeLists calls it last.
function(kp_test_environment)
  get_property(tests DIRECTORY PROPERTY TESTS)
  if(tests)
    set_tests_properties(${tests} PROPERTIES ENVIRONMENT_MODIFICATION "${KP_TEST_CACHE}")
  endif()
endfunction()

# kp_checked_test(NAME EXPECT COMMAND PROG ARGS...): passes only when the command exits 0 and its
# stdout or stderr matches the regular expression EXPECT ("" for the exit code alone); the script
# checks both itself (cli/expect_success.cmake; CTest's PASS_REGULAR_EXPRESSION ignores the exit
# code and is not used in this project; cli.harness_self_test shows failing commands fail).
function(kp_checked_test name expect)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "COMMAND")
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} "-DCMD=${arg_COMMAND}" "-DEXPECT=${expect}"
                                -P ${PROJECT_SOURCE_DIR}/tests/cli/expect_success.cmake)
endfunction()
# kp_cli_test(NAME EXPECT ARGS...): the same for `keypose ARGS...`.
function(kp_cli_test name expect)
  kp_checked_test(${name} "${expect}" COMMAND $<TARGET_FILE:keypose> ${ARGN})
endfunction()
add_test(NAME cli.harness_self_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/harness_self_test.sh
                                            ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_success.cmake)
add_subdirectory(core)
add_subdirectory(engine)
add_subdirectory(keypose)
add_subdirectory(synth)
add_subdirectory(labeling)
if(KEYPOSE_FUZZ)
  add_subdirectory(fuzz)
endif()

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
# keypose-bench never has MPI: started as an mpirun rank (the variable mpirun sets), it says so
# instead of training alone.
add_test(NAME cli.bench_rank_without_mpi
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose-bench>;bench;model;--train;--channels;4;--reps;1"
                 "-DENV=OMPI_COMM_WORLD_SIZE=2" "-DEXPECT=started by mpirun or srun.*no MPI support.*libopenmpi-dev"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
kp_cli_test(cli.data_inspect "\"frame_count\": 3" data inspect ${PROJECT_SOURCE_DIR}/tests/data/tod_sample --json
         --show ${CMAKE_CURRENT_BINARY_DIR}/inspect.png)
add_test(NAME cli.data_inspect_empty_folder
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;data;inspect;${CMAKE_CURRENT_SOURCE_DIR}/cli" "-DENV=KEYPOSE_X=1"
                 "-DEXPECT=no TOD sequences found" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
kp_cli_test(cli.bench_data "samples_per_s" bench data --batch 8 --batches 2 --json)
kp_cli_test(cli.devices "\"chosen\": 0" devices --json)
kp_cli_test(cli.bench_ops_small "percent_of_peak" bench ops --channels 8 --height 24 --width 32 --reps 1 --json)
set_tests_properties(cli.devices_without_vulkan_driver cli.bench_without_vulkan_driver cli.unknown_device cli.devices
                     cli.bench_ops_small cli.data_inspect cli.data_inspect_empty_folder cli.bench_data PROPERTIES TIMEOUT 120)

# The model commands end to end on a tiny config: train -> model table -> eval -> predict.
set(KP_CLI_MODEL ${CMAKE_CURRENT_BINARY_DIR}/cli_model)
set(KP_SAMPLE ${PROJECT_SOURCE_DIR}/tests/data/tod_sample)
set(KP_FRAME ${KP_SAMPLE}/bottle_0/texture_5_pose_0)
kp_cli_test(cli.train "\"steps\": 4" train --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml --data ${KP_SAMPLE}
         --val ${KP_SAMPLE} --watch ${KP_SAMPLE} --out ${KP_CLI_MODEL} --overwrite --json)
set_tests_properties(cli.train PROPERTIES FIXTURES_SETUP cli_model)
# A model folder is never replaced without --overwrite, and a failed run leaves nothing behind.
kp_checked_test(cli.gpu_paths "the GPU paths: race-checked and unmapped training and prediction, faults ended cleanly and resumed"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/gpu_paths.sh $<TARGET_FILE:keypose>
                 ${PROJECT_SOURCE_DIR}/configs/small_cpu.yaml ${PROJECT_SOURCE_DIR}/tests/data/tod_sample
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_gpu_paths)
set_tests_properties(cli.gpu_paths PROPERTIES TIMEOUT 300)
kp_checked_test(cli.familiarity "the familiarity check: calibrated by train, training frames familiar, blank pairs flagged"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/familiarity.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/familiarity.yaml ${CMAKE_CURRENT_BINARY_DIR}/cli_familiarity)
set_tests_properties(cli.familiarity PROPERTIES TIMEOUT 300)
kp_checked_test(cli.train_model_folder "train refuses a model folder and leaves nothing behind"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/train_model_folder.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml ${KP_SAMPLE} ${KP_CLI_MODEL}
                 ${CMAKE_CURRENT_BINARY_DIR}/train_model_folder)
set_tests_properties(cli.train_model_folder PROPERTIES FIXTURES_REQUIRED cli_model TIMEOUT 300)
# Ctrl-C: the run stops after its step with a checkpoint and says how to resume (exit 130).
add_test(NAME cli.train_interrupted
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/train_interrupt.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml ${KP_SAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/interrupted)
set_tests_properties(cli.train_interrupted PROPERTIES TIMEOUT 300)
# kill -9 at random moments, resumed each time: the run ends with an unbroken run's weights.
kp_checked_test(cli.train_killed "equal the unbroken run's"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/train_kill.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml ${KP_SAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/killed)
set_tests_properties(cli.train_killed PROPERTIES TIMEOUT 300)
# Data-parallel training under mpirun (issue 18): two ranks on the device, against one process.
if(KEYPOSE_MPI)
  kp_checked_test(cli.train_mpi "--sync-bn equals 1 process at batch 8"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/train_mpi.sh $<TARGET_FILE:keypose> ${MPIEXEC_EXECUTABLE}
                   ${PROJECT_SOURCE_DIR}/configs/small_cpu.yaml ${KP_SAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/mpi)
  set_tests_properties(cli.train_mpi PROPERTIES TIMEOUT 400 LABELS mpi)
endif()
kp_cli_test(cli.model_table "trainable, [0-9]+ non-trainable" model --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml)
kp_cli_test(cli.eval "predict-the-mean baseline" eval --model ${KP_CLI_MODEL} --data ${KP_SAMPLE} --json ${CMAKE_CURRENT_BINARY_DIR}/eval.json
         --plot ${CMAKE_CURRENT_BINARY_DIR}/eval.png --baseline ${KP_SAMPLE})
set_tests_properties(cli.eval PROPERTIES FIXTURES_REQUIRED cli_model)
kp_cli_test(cli.predict "device time" predict --model ${KP_CLI_MODEL} --left ${KP_FRAME}/000001_L.png
         --right ${KP_FRAME}/000001_R.png --camera ${KP_FRAME}/data_params.pbtxt --box 380,380,80,120
         --cad ${PROJECT_SOURCE_DIR}/tests/data/tod_objects/bottle_0.obj --out ${CMAKE_CURRENT_BINARY_DIR}/pred.json
         --overlay ${CMAKE_CURRENT_BINARY_DIR}/pred.png)
set_tests_properties(cli.predict PROPERTIES FIXTURES_REQUIRED cli_model)
kp_cli_test(cli.predict_batch "3 frame" predict --model ${KP_CLI_MODEL} --data ${KP_SAMPLE} --quiet
         --out ${CMAKE_CURRENT_BINARY_DIR}/preds.json --overlay ${CMAKE_CURRENT_BINARY_DIR}/overlays)
set_tests_properties(cli.predict_batch PROPERTIES FIXTURES_REQUIRED cli_model)
kp_checked_test(cli.predict_find "predict and eval without a box"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/predict_find.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny_find.yaml ${KP_CLI_MODEL} ${KP_SAMPLE}
                 ${CMAKE_CURRENT_BINARY_DIR}/predict_find)
set_tests_properties(cli.predict_find PROPERTIES FIXTURES_REQUIRED cli_model TIMEOUT 300)
add_test(NAME cli.predict_crop_outside
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;predict;--model;${KP_CLI_MODEL};--left;${KP_FRAME}/000001_L.png;--right;${KP_FRAME}/000001_R.png;--camera;${KP_FRAME}/data_params.pbtxt;--center;5,5"
                 "-DENV=KEYPOSE_X=1" "-DEXPECT=lies outside the 1280x720 image's range where this model's crops fit: u from [0-9]+ to [0-9]+ and v from"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
set_tests_properties(cli.predict_crop_outside PROPERTIES FIXTURES_REQUIRED cli_model)
# Test-time mirroring: both passes run, and predict refuses to save the tensors of one of two.
kp_cli_test(cli.eval_mirror "test-time mirroring.*all +3 " eval --model ${KP_CLI_MODEL} --data ${KP_SAMPLE} --mirror-average --quiet)
set_tests_properties(cli.eval_mirror PROPERTIES FIXTURES_REQUIRED cli_model)
kp_cli_test(cli.predict_mirror "device time" predict --model ${KP_CLI_MODEL} --left ${KP_FRAME}/000001_L.png
         --right ${KP_FRAME}/000001_R.png --camera ${KP_FRAME}/data_params.pbtxt --box 380,380,80,120 --mirror-average)
set_tests_properties(cli.predict_mirror PROPERTIES FIXTURES_REQUIRED cli_model)
add_test(NAME cli.predict_mirror_tensors
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;predict;--model;${KP_CLI_MODEL};--data;${KP_SAMPLE};--mirror-average;--save-tensors;${CMAKE_CURRENT_BINARY_DIR}/mirror_tensors"
                 "-DENV=KEYPOSE_X=1" "-DEXPECT=--save-tensors records one forward pass" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
set_tests_properties(cli.predict_mirror_tensors PROPERTIES FIXTURES_REQUIRED cli_model)
set_tests_properties(cli.train cli.model_table cli.eval cli.predict cli.predict_batch cli.predict_crop_outside
                     cli.eval_mirror cli.predict_mirror PROPERTIES TIMEOUT 300)

# What a new user tripped over (issue 33): each case checks its exit code, its message and the disk.
foreach(case config_typo board_typo device_after_subcommand raw_pairs center_outside resume_past_end
             steps_scale_schedule tuning_progress scaled_board truncated_png labels_as_camera object_name
             bop_camera_size)
  kp_checked_test(cli.new_user_${case} "new-user case ${case}: as the issue asks"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/new_user.sh ${case} $<TARGET_FILE:keypose> ${KP_SAMPLE} ${KP_CLI_MODEL}
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_label_scan ${CMAKE_CURRENT_BINARY_DIR}/new_user)
  set_tests_properties(cli.new_user_${case} PROPERTIES FIXTURES_REQUIRED "cli_model;label_scan" TIMEOUT 300)
endforeach()

# The installed package (issue 20): an example program built against `cmake --install` alone
# predicts what the tool predicts; `cpack -G DEB` gives packages with their dependencies declared.
kp_checked_test(cli.install_example "equal keypose predict's"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/install_example.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${KP_CLI_MODEL} ${KP_FRAME} ${PROJECT_SOURCE_DIR}/tests/data/tod_objects/bottle_0.obj
                 ${CMAKE_CURRENT_BINARY_DIR}/install_example)
set_tests_properties(cli.install_example PROPERTIES FIXTURES_REQUIRED cli_model TIMEOUT 600)
kp_checked_test(cli.debian_package "the tool runs"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/debian_package.sh ${PROJECT_BINARY_DIR}
                                         ${CMAKE_CURRENT_BINARY_DIR}/debian_package ${PROJECT_VERSION})
set_tests_properties(cli.debian_package PROPERTIES TIMEOUT 600)

# ONNX export (issue 20): every fusion and head through ONNX's checker and onnxruntime (npm).
kp_checked_test(cli.onnx_export "runs in onnxruntime as in keypose"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/onnx_export.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml ${KP_SAMPLE} ${CMAKE_CURRENT_SOURCE_DIR}/onnx/run_onnx.js
                 ${PROJECT_SOURCE_DIR}/build/onnxruntime-node ${CMAKE_CURRENT_BINARY_DIR}/onnx_export)
set_tests_properties(cli.onnx_export PROPERTIES TIMEOUT 600)

# The Python module (issue 39): pytest on the build tree's module, against the tool's output on the
# sample frame, with an installed prefix and the example (tests/python).
if(KEYPOSE_PYTHON)
  add_test(NAME python.module
           COMMAND ${KEYPOSE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_CURRENT_BINARY_DIR}/python_tmp ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.module PROPERTIES FIXTURES_REQUIRED "cli_model;cli_densefusion" TIMEOUT 300 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;KEYPOSE_CLI=$<TARGET_FILE:keypose>;KEYPOSE_TEST_MODEL=${KP_CLI_MODEL};KEYPOSE_DENSEFUSION_WORK=${CMAKE_CURRENT_BINARY_DIR}/densefusion;KEYPOSE_SAMPLE=${KP_SAMPLE};KEYPOSE_CAD=${PROJECT_SOURCE_DIR}/tests/data/tod_objects/bottle_0.obj;KEYPOSE_BUILD=${PROJECT_BINARY_DIR}")
endif()

# Synthetic scans from the command line.
kp_cli_test(cli.synth "\"frames\": 3" synth --out ${CMAKE_CURRENT_BINARY_DIR}/cli_scan --object cup --frames 3
         --texture checker --overwrite --json)
add_test(NAME cli.synth_unknown_object
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;synth;--out;${CMAKE_CURRENT_BINARY_DIR}/cli_bad_scan;--object;vase"
                 "-DENV=KEYPOSE_X=1" "-DEXPECT=unknown object 'vase'" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
kp_cli_test(cli.bench_synth "frames_per_s" bench synth --count 2 --json)
set_tests_properties(cli.synth cli.synth_unknown_object cli.bench_synth PROPERTIES TIMEOUT 300)

# A corpus from the command line, then training and evaluation through its split file: the
# training keeps a best checkpoint and draws its learning curve.
set(KP_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/cli_corpus)
kp_cli_test(cli.synth_corpus "\"scans\": 6" synth corpus --out ${KP_CORPUS} --objects cup --instances 2 --textures 3
         --test-textures 1 --val-textures 1 --poses 1 --frames 3 --width 480 --overwrite --json)
set_tests_properties(cli.synth_corpus PROPERTIES FIXTURES_SETUP cli_corpus)
kp_cli_test(cli.train_split "\"best\".*\"learning_curve\": \"[^\"]*learning_curve.png\"" train --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml
         --split ${KP_CORPUS}/split.json --out ${CMAKE_CURRENT_BINARY_DIR}/cli_corpus_model --overwrite --quiet --json)
set_tests_properties(cli.train_split PROPERTIES FIXTURES_REQUIRED cli_corpus FIXTURES_SETUP cli_corpus_model)
kp_cli_test(cli.eval_split "all +6 .*predict-the-mean baseline" eval --model ${CMAKE_CURRENT_BINARY_DIR}/cli_corpus_model/best
         --split ${KP_CORPUS}/split.json --set test_instance --quiet)
set_tests_properties(cli.eval_split PROPERTIES FIXTURES_REQUIRED cli_corpus_model)
# keypose ablate (issue 37): the study's command on that corpus, 2 steps per variant (about a minute).
kp_checked_test(cli.ablate "ablate: every variant trained and evaluated"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/ablate.sh $<TARGET_FILE:keypose> ${KP_CORPUS}/split.json
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny.yaml ${CMAKE_CURRENT_BINARY_DIR}/ablate)
set_tests_properties(cli.ablate PROPERTIES FIXTURES_REQUIRED cli_corpus TIMEOUT 400)
# The RGB-D baseline (issue 38): its own corpus with registered depth, trained 4 steps, evaluated, predicted.
kp_checked_test(cli.densefusion "densefusion: refused without depth, trained, evaluated, predicted"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/densefusion.sh $<TARGET_FILE:keypose>
                 ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny_densefusion.yaml ${KP_SAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/densefusion)
# Its folder (the corpus with depth, the model) is also the Python module's DenseFusion fixture.
set_tests_properties(cli.densefusion PROPERTIES TIMEOUT 300 FIXTURES_SETUP cli_densefusion)
add_test(NAME cli.eval_split_unknown_set
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;eval;--model;${CMAKE_CURRENT_BINARY_DIR}/cli_corpus_model/best;--split;${KP_CORPUS}/split.json;--set;test"
                 "-DEXPECT=split.json: no sequences in set 'test'; it has test_instance \\(2\\), test_texture \\(1\\)" -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
set_tests_properties(cli.eval_split_unknown_set PROPERTIES FIXTURES_REQUIRED cli_corpus_model)
set_tests_properties(cli.synth_corpus cli.train_split cli.eval_split PROPERTIES TIMEOUT 300)

# The labeling commands on a small synthetic scan: synth -> label steps -> run.
set(KP_LABEL_SCAN ${CMAKE_CURRENT_BINARY_DIR}/cli_label_scan)
set(KP_LABELS ${CMAKE_CURRENT_BINARY_DIR}/cli_labels)
add_test(NAME cli.label_scan COMMAND keypose synth --out ${KP_LABEL_SCAN} --object bottle --frames 12 --overwrite --quiet)
set_tests_properties(cli.label_scan PROPERTIES FIXTURES_SETUP label_scan)
kp_cli_test(cli.label_detect "12 of 12 frames posed" label detect --scan ${KP_LABEL_SCAN} --out ${KP_LABELS} --quiet)
set_tests_properties(cli.label_detect PROPERTIES FIXTURES_REQUIRED label_scan FIXTURES_SETUP label_detect)
add_test(NAME cli.label_select COMMAND keypose label select --scan ${KP_LABEL_SCAN} --out ${KP_LABELS} --views 6)
kp_cli_test(cli.label_triangulate "accepted" label triangulate --scan ${KP_LABEL_SCAN} --out ${KP_LABELS}
         --clicks ${KP_LABEL_SCAN}/clicks.json)
set_tests_properties(cli.label_triangulate PROPERTIES FIXTURES_SETUP label_triangulate)
kp_cli_test(cli.label_propagate "12 frames labelled" label propagate --scan ${KP_LABEL_SCAN} --out ${KP_LABELS}
         --clicks ${KP_LABEL_SCAN}/clicks.json --cad ${KP_LABEL_SCAN}/object.obj --overwrite)
set_tests_properties(cli.label_propagate PROPERTIES FIXTURES_REQUIRED "label_detect;label_triangulate"
                     FIXTURES_SETUP label_propagate)
kp_cli_test(cli.label_mc "3D RMSE" label mc --scan ${KP_LABEL_SCAN} --out ${KP_LABELS} --trials 300 --quiet)
set_tests_properties(cli.label_mc PROPERTIES FIXTURES_REQUIRED "label_detect;label_triangulate")
kp_cli_test(cli.label_warp_depth "into frame 000004" label warp-depth --scan ${KP_LABEL_SCAN} --out ${KP_LABELS}
         --depth ${KP_LABEL_SCAN}/depth/000004_true.png --depth-camera ${KP_LABEL_SCAN}/depth/camera.json --frame 000004
         --output ${CMAKE_CURRENT_BINARY_DIR}/warped_depth.png)
set_tests_properties(cli.label_warp_depth PROPERTIES FIXTURES_REQUIRED label_detect FIXTURES_SETUP label_warp_depth)
# The labelled sequence as a BOP scene, with the warped depth of frame 000004 (issue 20).
kp_checked_test(cli.label_export_bop "passes the field-by-field check"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/export_bop.sh $<TARGET_FILE:keypose> ${KP_LABELS}/sequence
                 ${KP_LABEL_SCAN}/object.obj ${CMAKE_CURRENT_SOURCE_DIR}/labeling/check_bop.py
                 ${CMAKE_CURRENT_BINARY_DIR}/label_bop ${CMAKE_CURRENT_BINARY_DIR}/warped_depth.png 000004)
set_tests_properties(cli.label_export_bop PROPERTIES FIXTURES_REQUIRED "label_propagate;label_warp_depth" TIMEOUT 300)
kp_cli_test(cli.label_run "frames labelled" label run --scan ${KP_LABEL_SCAN} --out ${CMAKE_CURRENT_BINARY_DIR}/cli_labels_run
         --clicks ${KP_LABEL_SCAN}/clicks.json --overwrite --quiet)
set_tests_properties(cli.label_run PROPERTIES FIXTURES_REQUIRED label_scan)
# The labeling page in headless Chromium (tests/labeling/label_page_test.py): clicks at the truth
# through `label run --serve`, and a wrong click flagged and rejected through `label serve`.
foreach(scenario truth wrong-click)
  add_test(NAME browser.label_page_${scenario}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/labeling/label_page_test.py ${scenario}
                   $<TARGET_FILE:keypose> ${KP_LABEL_SCAN} ${CMAKE_CURRENT_BINARY_DIR}/label_page_${scenario}
                   ${CMAKE_CURRENT_BINARY_DIR}/label_page_screenshots)
  set_tests_properties(browser.label_page_${scenario} PROPERTIES FIXTURES_REQUIRED label_scan TIMEOUT 300
                       LABELS browser)
endforeach()
add_test(NAME cli.label_run_without_clicks
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;label;run;--scan;${KP_LABEL_SCAN};--out;${CMAKE_CURRENT_BINARY_DIR}/cli_labels_none"
                 "-DEXPECT=clicks.json does not exist; give --clicks FILE, or --serve to click them in the browser"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.label_serve_without_keypoints
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;label;serve;--scan;${KP_LABEL_SCAN};--out;${KP_LABELS};--clicks;${CMAKE_CURRENT_BINARY_DIR}/no_clicks.json;--port;0"
                 "-DEXPECT=how many keypoints to click. Give --keypoints N or --cad FILE"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
add_test(NAME cli.label_run_serve_without_keypoints
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;label;run;--serve;--scan;${KP_LABEL_SCAN};--out;${CMAKE_CURRENT_BINARY_DIR}/cli_labels_none"
                 "-DEXPECT=how many keypoints to click. Give --keypoints N or --cad FILE"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
set_tests_properties(cli.label_run_without_clicks cli.label_run_serve_without_keypoints PROPERTIES FIXTURES_REQUIRED label_scan)
set_tests_properties(cli.label_select cli.label_triangulate cli.label_serve_without_keypoints
                     PROPERTIES FIXTURES_REQUIRED label_detect)
set_tests_properties(cli.label_scan cli.label_detect cli.label_select cli.label_triangulate cli.label_propagate cli.label_mc
                     cli.label_warp_depth cli.label_run PROPERTIES TIMEOUT 300)

# The demo on a very small scale (8 frames, a 2-instance, 3-texture corpus, the tiny model with
# the finder's head): every step runs, the summary names both held-out sets and the finder's
# numbers on them and the real frames; a second run reuses every step; a step that fails is
# named with its log.
set(KP_DEMO ${CMAKE_CURRENT_BINARY_DIR}/cli_demo)
set(KP_DEMO_ARGS demo --out ${KP_DEMO} --config ${CMAKE_CURRENT_SOURCE_DIR}/configs/tiny_find.yaml --frames 8 --instances 2
    --textures 3 --heldout-textures 1 --poses 1 --corpus-frames 3 --predict-frames 1 --object-free-frames 2)
kp_checked_test(cli.demo "the demo summary's verdicts follow its numbers"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/check_demo_summary.py $<TARGET_FILE:keypose>
                 ${KP_DEMO_ARGS} --fresh --json)
set_tests_properties(cli.demo PROPERTIES FIXTURES_SETUP cli_demo)
kp_cli_test(cli.demo_reuses_finished_steps "reused.*reused.*reused.*reused.*reused.*reused.*reused.*reused: finished by an earlier run" ${KP_DEMO_ARGS} --quiet)
set_tests_properties(cli.demo_reuses_finished_steps PROPERTIES FIXTURES_REQUIRED cli_demo FIXTURES_SETUP cli_demo_reused)
# The demo's labelled sequence as a BOP scene (issue 20's acceptance).
kp_checked_test(cli.demo_export_bop "passes the field-by-field check"
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/export_bop.sh $<TARGET_FILE:keypose> ${KP_DEMO}/labels/sequence
                 ${KP_DEMO}/scans/bottle_wood/object.obj ${CMAKE_CURRENT_SOURCE_DIR}/labeling/check_bop.py
                 ${CMAKE_CURRENT_BINARY_DIR}/demo_bop)
set_tests_properties(cli.demo_export_bop PROPERTIES FIXTURES_REQUIRED cli_demo TIMEOUT 300)
add_test(NAME cli.demo_failing_step
         COMMAND ${CMAKE_COMMAND}
                 "-DCMD=$<TARGET_FILE:keypose>;demo;--out;${KP_DEMO};--config;${CMAKE_CURRENT_SOURCE_DIR}/configs/broken.yaml;--frames;8;--instances;2;--textures;3;--heldout-textures;1;--poses;1;--corpus-frames;3;--quiet"
                 "-DENV=KEYPOSE_X=1" "-DEXPECT=demo step 4 \\(train: .*failed.*its log is .*cli_demo/logs/train.log"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)
set_tests_properties(cli.demo_failing_step PROPERTIES FIXTURES_REQUIRED cli_demo_reused)
set_tests_properties(cli.demo cli.demo_reuses_finished_steps cli.demo_failing_step PROPERTIES TIMEOUT 300)

# A training step's profile for a recipe: the model taken from the config, device time per op
# family, the convolutions among them.
add_test(NAME cli.bench_model_profile
         COMMAND ${CMAKE_COMMAND}
                 "-DCMD=$<TARGET_FILE:keypose>;bench;model;--config;${CMAKE_SOURCE_DIR}/configs/small_cpu.yaml;--batch;1;--train;--profile;--no-tune;--reps;1;--json"
                 "-DTRUE=train_profile.0.ms;train_profile.0.dispatches;train_samples_per_s;train_host_ms_per_step"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_json.cmake)
set_tests_properties(cli.bench_model_profile PROPERTIES TIMEOUT 300)

# The demo as a user runs it, with the recipe's schedule in half its steps (--steps 1200; the
# user's demo trains 2400): on stop 49's CI machine the full recipe beside the suite ran past 40
# minutes (training at 4-5 samples/s, a third of earlier machines' speed), so CI gates the same
# pipeline on half the training. It must beat the predict-the-mean baseline on 3D, image and
# disparity error on the held-out texture and on the held-out instance, and stay near the numbers
# of short runs (1600 steps: 42.6 and 34.6 mm, UV 0.62 and 0.65 of the baseline's; 2400: 32 and
# 31 mm): held-out MAE at most 60 mm and UV error at most 0.85 of the baseline's on both.
# Mutation: a model five times worse than today's (about 160 mm, still under the baseline's
# 184 mm) fails the MAE bounds; it passed when only the baseline was asked for.
# The familiarity check (issue 33): the real frames of the dataset, where the demo's model is worse
# than the mean, are all flagged unlike the training data, at most 5 % of the held-out frames are
# (measured 1.6 % and 1.7 %). Mutation: without the mirror measurement the real frames pass as
# familiar (features alone: 0.66-0.68 of their limit).
add_test(NAME demo.beats_the_baseline
         COMMAND ${CMAKE_COMMAND}
                 "-DCMD=$<TARGET_FILE:keypose>;demo;--out;${CMAKE_CURRENT_BINARY_DIR}/demo_full;--steps;1200;--fresh;--json"
                 "-DTRUE=heldout_texture.beats_baseline_on.mae_mm;heldout_texture.beats_baseline_on.uv_px;heldout_texture.beats_baseline_on.disparity_px;heldout_instance.beats_baseline_on.mae_mm;heldout_instance.beats_baseline_on.uv_px;heldout_instance.beats_baseline_on.disparity_px;beats_baseline"
                 "-DAT_MOST=heldout_texture.model.mae_mm<=60;heldout_instance.model.mae_mm<=60;heldout_texture.model.uv_px<=0.85*heldout_texture.baseline.uv_px;heldout_instance.model.uv_px<=0.85*heldout_instance.baseline.uv_px;heldout_texture.unfamiliar_share<=0.05;heldout_instance.unfamiliar_share<=0.05"
                 "-DAT_LEAST=real_frames.unfamiliar_share>=1"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_json.cmake)
# COST: ctest -j starts it first (a fresh clone has no timings of earlier runs; in declaration
# order it began after 69 others, minutes in), so that the suite ends when it does. TIMEOUT: room
# for a machine slower still than stop 49's (FMA peak 54 GFLOP/s against 74-92 on earlier ones).
set_tests_properties(demo.beats_the_baseline PROPERTIES TIMEOUT 3600 LABELS demo COST 100000)

# The printable board: the picture and its YAML; a name that is not a PNG is refused.
kp_cli_test(cli.board "1102x866 px at 50 dpi = 559.8 x 439.9 mm, 8 tag36h11 tags" board --out ${CMAKE_CURRENT_BINARY_DIR}/cli_board/board.png --dpi 50)
add_test(NAME cli.board_not_png
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:keypose>;board;--out;${CMAKE_CURRENT_BINARY_DIR}/board.jpg"
                 "-DENV=KEYPOSE_X=1" "-DEXPECT=board.jpg: the board picture must be a .png file"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.cmake)

# The arrows of DESIGN.md: no include crosses one (scripts/check-arrows.sh; the build's include
# roots enforce the same for every compiled file).
# Both pass on exit status 0 only.
add_test(NAME structure.arrows COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-arrows.sh ${PROJECT_SOURCE_DIR})
# The C++ style: every tracked file as scripts/format.sh (clang-format, .clang-format) leaves it.
add_test(NAME structure.format COMMAND ${PROJECT_SOURCE_DIR}/scripts/format.sh --check ${PROJECT_SOURCE_DIR})

# The checked build's CI subset (scripts/test.sh --sanitize -L sanitize): every test of this
# folder but the full demo, the ablation study (28 child runs of train, eval and predict, each
# checked by its own tests in the subset; a minute of CI kept), keypose-bench's (the subset builds the
# keypose tool, not keypose-bench), the installed package's two (an instrumented library does
# not link into an uninstrumented program, nor belongs in a package) and the two source checks
# (scripts, no instrumented code: 47 s of the checked build's CI), with the readers', synth's
# and labeling's suites (labelled there).
set(kp_not_sanitized demo.beats_the_baseline cli.bench_rank_without_mpi cli.install_example
                     cli.debian_package cli.ablate structure.arrows structure.format)
get_property(kp_cli_tests DIRECTORY PROPERTY TESTS)
foreach(t ${kp_cli_tests})
  if(NOT t IN_LIST kp_not_sanitized)
    set_property(TEST ${t} APPEND PROPERTY LABELS sanitize)
  endif()
endforeach()

kp_test_environment()
# Every core for the demo's training: scripts/test.sh gives the other tests one lavapipe thread each.
set_property(TEST demo.beats_the_baseline APPEND PROPERTY ENVIRONMENT_MODIFICATION "LP_NUM_THREADS=unset:")
