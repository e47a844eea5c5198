// The SPIR-V of every shader in shaders/, compiled and embedded at build time (cmake/Shaders.cmake).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace kp::shaders {

struct ShaderBlob {
  std::string_view name;  // file stem: "conv2d" for shaders/conv2d.comp
  const std::uint32_t* words;
  std::size_t count;
};

std::span<const ShaderBlob> all();

}  // namespace kp::shaders
