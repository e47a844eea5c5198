// Each engine test process writes to the build's shader_log folder (KEYPOSE_SHADER_LOG), at its
// end, the tests it ran and the shaders it dispatched (one file per process). The test
// engine.every_shader_is_dispatched (scripts/check-shader-use.sh) reads them all after the suite
// and fails on a shader that no test dispatches.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "engine/kernel.h"

namespace kp::test {
namespace {

// The test binary's file name, as the check lists its tests.
std::string binary() { return std::filesystem::read_symlink("/proc/self/exe").filename().string(); }

class ShaderLog : public testing::EmptyTestEventListener {
 public:
  void OnTestStart(const testing::TestInfo& t) override {
    tests_.push_back(binary() + ":" + t.test_suite_name() + "." + t.name());
  }
  void OnTestProgramEnd(const testing::UnitTest&) override {
    const std::filesystem::path dir = KEYPOSE_SHADER_LOG;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    std::ofstream out(dir / (std::to_string(::getpid()) + ".txt"));
    for (const auto& t : tests_) out << "test " << t << "\n";
    for (const auto& s : shaders_used()) out << "shader " << s << "\n";
  }

 private:
  std::vector<std::string> tests_;
};

// Registered before main: gtest_main's InitGoogleTest keeps the listeners appended so far.
const bool registered = [] {
  testing::UnitTest::GetInstance()->listeners().Append(new ShaderLog);
  return true;
}();

}  // namespace
}  // namespace kp::test
