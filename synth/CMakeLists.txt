# Synthetic scans and training corpora: textures, the printed board, glass shapes, the ray tracer,
# trajectories, TOD output with truth. On core, tags and keypose_data; never the engine.
add_library(keypose_synth STATIC corpus.cpp depth_sensor.cpp renderer.cpp scan.cpp scene.cpp shapes.cpp texture.cpp trajectory.cpp)
kp_include_root(keypose_synth synth)
target_link_libraries(keypose_synth PUBLIC keypose_data keypose_tags nlohmann_json::nlohmann_json)
# The ray tracer's inner loops (pure arithmetic on in-memory scenes, no input parsing) run 20-30x
# slower under ASan + UBSan, which puts every rendering test of a checked build at minutes; the
# CI's checked build (KEYPOSE_SANITIZE_RENDERER OFF) leaves them uninstrumented, the full
# `scripts/test.sh --sanitize` checks them too.
option(KEYPOSE_SANITIZE_RENDERER "Instrument the ray tracer in a sanitizer build" ON)
if(KEYPOSE_SANITIZE AND NOT KEYPOSE_SANITIZE_RENDERER)
  set_source_files_properties(renderer.cpp scene.cpp shapes.cpp PROPERTIES COMPILE_OPTIONS
                              "-fno-sanitize=address,undefined;-fno-sanitize-coverage=trace-pc-guard,trace-cmp")
endif()
