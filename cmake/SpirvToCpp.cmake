# cmake -DIN=x.spv -DOUT=x.spv.cpp -DNAME=x -P SpirvToCpp.cmake
# Writes the SPIR-V words of IN as a C++ array kp::shaders::<NAME>_spv.
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" len)
math(EXPR rem "${len} % 8")
if(NOT rem EQUAL 0 OR len EQUAL 0)
  message(FATAL_ERROR "${IN}: not a SPIR-V module (size is not a multiple of 4 bytes)")
endif()
# Bytes are little-endian: regroup every 4 bytes "b0b1b2b3" into the word 0xb3b2b1b0.
string(REGEX REPLACE "(..)(..)(..)(..)" "0x\\4\\3\\2\\1u," words "${hex}")
string(REGEX REPLACE "(([^,]*,){8})" "\\1\n" words "${words}")
math(EXPR count "${len} / 8")
file(WRITE ${OUT} "// Generated from ${IN}. Do not edit.\n#include <cstddef>\n#include <cstdint>\nnamespace kp::shaders {\nextern const std::uint32_t ${NAME}_spv[];\nextern const std::size_t ${NAME}_spv_words;\nconst std::uint32_t ${NAME}_spv[] = {\n${words}\n};\nconst std::size_t ${NAME}_spv_words = ${count};\n}  // namespace kp::shaders\n")
