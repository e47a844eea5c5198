// SplitMix64's finaliser: well-mixed, independent seeds from small counters, so that a draw
// depends only on (seed, what it is for), never on the order things happen to run in.
#pragma once

#include <cstdint>

namespace kp {

inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace kp
