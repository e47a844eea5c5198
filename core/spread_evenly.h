// Picking a subset that covers a whole list, as predict --frames and the familiarity check's
// calibration pick frames from many sequences: every part of the list is represented.
#pragma once

#include <cstddef>
#include <vector>

namespace kp {

// `n` elements of `v` at even steps from its start; all of `v` when n is 0 or not smaller.
template <class T>
std::vector<T> spread_evenly(std::vector<T> v, std::size_t n) {
  if (n == 0 || n >= v.size()) return v;
  std::vector<T> picked;
  picked.reserve(n);
  for (std::size_t i = 0; i < n; ++i) picked.push_back(v[i * v.size() / n]);
  return picked;
}

}  // namespace kp
