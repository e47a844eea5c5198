# Synthetic scans and training corpora: textures, the printed board, glass shapes, the ray tracer,
# trajectories, TOD output with truth. On core, tags and keypose_data; never the engine.
add_library(keypose_synth STATIC corpus.cpp renderer.cpp scan.cpp scene.cpp shapes.cpp texture.cpp trajectory.cpp)
kp_include_root(keypose_synth synth)
target_link_libraries(keypose_synth PUBLIC keypose_data keypose_tags nlohmann_json::nlohmann_json)
