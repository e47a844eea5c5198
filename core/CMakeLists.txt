# The bottom layer (below the engine): errors, atomic file writes, the worker pool. It depends on
# the standard library only, so every module may use it.
add_library(keypose_core STATIC atomic_file.cpp parallel.cpp)
target_include_directories(keypose_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(keypose_core PUBLIC Threads::Threads)
