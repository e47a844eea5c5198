# A compiler cache (Debian's ccache, which scripts/setup.sh installs) when one is installed, so
# that a fresh clone's build, CI's, reuses the objects of any earlier build on the machine of the
# same sources, compiler and flags. base_dir is the source tree: ccache rewrites the absolute
# paths under it relative to each compile's folder, so that every clone hashes alike; the debug
# info (the checked build's) is written relative to it for the same reason (ccache would otherwise
# hash each clone's folder). -DKEYPOSE_CCACHE=OFF compiles without it.
option(KEYPOSE_CCACHE "Compile through ccache when it is installed" ON)
find_program(KEYPOSE_CCACHE_PROGRAM ccache)
if(KEYPOSE_CCACHE AND KEYPOSE_CCACHE_PROGRAM)
  # The project compiles C++ only (project(... LANGUAGES CXX)), so there is no C launcher to set.
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR} ${KEYPOSE_CCACHE_PROGRAM})
  add_compile_options(-fdebug-prefix-map=${PROJECT_SOURCE_DIR}=.)
  message(STATUS "KeyPose: compiling through ${KEYPOSE_CCACHE_PROGRAM}")
endif()
