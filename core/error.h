// The error type of the whole project. Every failure names the operation or file, the values
// involved and, where there is one, the fix; nothing in the project aborts the process.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace kp {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
template <class... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

// KP_REQUIRE(cond, parts...): throws kp::Error with the streamed parts when cond is false.
#define KP_REQUIRE(cond, ...)                                          \
  do {                                                                 \
    if (!(cond)) throw ::kp::Error(::kp::detail::concat(__VA_ARGS__)); \
  } while (0)

}  // namespace kp
