# Per-library include roots that enforce the arrows of DESIGN.md at compile time.
#
#   kp_include_root(<target> <folder>... [GENERATED <folder>...])
#
# makes <build>/include_roots/<target>/ hold a symbolic link for each source folder (e.g.
# "labeling", or "keypose/data" as keypose/data inside it; GENERATED folders link into the build
# tree) and adds it as the target's PUBLIC include directory. A library thus sees its own headers
# and, through PUBLIC linking, those of the libraries it links, and nothing else: an include of a
# module it may not depend on (say "engine/tensor.h" from labeling/) fails to compile. The link
# graph in the CMakeLists is then the arrow diagram, and scripts/check-arrows.sh checks the
# includes against DESIGN.md as well.
function(kp_include_root target)
  cmake_parse_arguments(PARSE_ARGV 1 KP "" "" "GENERATED")
  set(root ${PROJECT_BINARY_DIR}/include_roots/${target})
  foreach(kind SOURCE GENERATED)
    if(kind STREQUAL "SOURCE")
      set(folders ${KP_UNPARSED_ARGUMENTS})
      set(base ${PROJECT_SOURCE_DIR})
    else()
      set(folders ${KP_GENERATED})
      set(base ${PROJECT_BINARY_DIR})
    endif()
    foreach(folder IN LISTS folders)
      get_filename_component(parent ${root}/${folder} DIRECTORY)
      file(MAKE_DIRECTORY ${parent})
      file(CREATE_LINK ${base}/${folder} ${root}/${folder} SYMBOLIC)
    endforeach()
  endforeach()
  # Installed, every library's headers sit under one root, include/keypose (cmake/Install.cmake).
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${root}> $<INSTALL_INTERFACE:include/keypose>)
endfunction()
