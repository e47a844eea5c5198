// The project's version. It is written once, in project(keypose VERSION ...) of the top
// CMakeLists.txt; the build passes it here (KEYPOSE_VERSION_STRING, also to programs built
// against the installed package), and the package config and the Debian package take it from there.
#pragma once

namespace kp {
inline constexpr const char* kVersion = KEYPOSE_VERSION_STRING;
}  // namespace kp
