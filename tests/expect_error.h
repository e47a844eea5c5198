// One helper for every test suite: f must throw a kp::Error whose message contains every one of
// `parts` (the tool's errors name the file, value and problem).
#pragma once

#include <gtest/gtest.h>

#include <initializer_list>
#include <string>

#include "core/error.h"

namespace kp::test {

template <class F>
void expect_error(F&& f, std::initializer_list<std::string> parts) {
  try {
    f();
    ADD_FAILURE() << "no error thrown";
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "message lacks '" << p << "': " << msg;
  }
}

// f must throw a kp::Error with exactly this message.
template <class F>
void expect_error_exactly(F&& f, const std::string& message) {
  try {
    f();
    ADD_FAILURE() << "no error thrown; expected: " << message;
  } catch (const Error& e) { EXPECT_EQ(std::string(e.what()), message); }
}

}  // namespace kp::test
