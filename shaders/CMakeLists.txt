# The compute kernels: every shaders/*.comp is compiled to SPIR-V, validated and embedded in the
# engine (cmake/Shaders.cmake); the *.glsl files are their shared includes.
file(GLOB KEYPOSE_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
file(GLOB KEYPOSE_SHADER_INCLUDES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.glsl)
keypose_embed_shaders(keypose_shaders SOURCES ${KEYPOSE_SHADER_SOURCES} INCLUDES ${KEYPOSE_SHADER_INCLUDES})
