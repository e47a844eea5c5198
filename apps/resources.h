// The files the tool's commands default to (the recipes in configs/, the public sample): beside
// an installed binary in <prefix>/share/keypose (cmake/Install.cmake), else in the source tree
// it was built from.
#pragma once

#include <string>

namespace kp::app {

// "configs/small_cpu.yaml", "tod_sample", ...: the installed copy if there is one.
std::string resource_path(const std::string& relative);

}  // namespace kp::app
