// Helpers shared by the engine tests: one lavapipe (or $KEYPOSE_DEVICE) context for the whole
// run, random inputs, GPU-vs-reference comparison and finite differences.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "engine/context.h"
#include "engine/ref/reference.h"
#include "engine/tensor.h"
#include "tests/engine/fp32_bound.h"

namespace kp {
// Readable parameter names in test output.
inline void PrintTo(const Shape& s, std::ostream* os) { *os << s.str(); }
}  // namespace kp

namespace kp::test {

// The shared test context; it poisons every new tensor with NaN.
Context& ctx();

// The current test's seed (KEYPOSE_TEST_SEED and the test's name; printed when it fails) and the
// generator it seeds at the start of each test: tests that draw their own values (shapes,
// indices) take them from here, so a failure replays.
std::uint64_t test_seed();
std::mt19937_64& test_rng();

// Random values (normal, mean 0, sd 1) from the test's generator: fresh on every call.
std::vector<float> random_values(std::int64_t n, float scale = 1.0f);
ref::Array random_array(const Shape& s, float scale = 1.0f);
// Batch norm scales with |gamma| >= 0.5 and a random sign: the paths that recover a batch
// norm's input from its output divide by gamma, so their float error grows as 1/|gamma|.
ref::Array random_scales(std::int64_t channels);
// The same values on the device.
Tensor to_device(const ref::Array& a);
// A device tensor filled with NaN, for outputs: elements a kernel does not write fail the check.
Tensor poisoned(const Shape& s);

// ||gpu - ref|| / ||ref|| (or ||gpu|| when ref is zero); NaN when gpu has a NaN. For statistical
// error measures (Winograd's, a whole training step's); kernels are checked element by element
// at their fp32 bound (fp32_bound.h).
double rel_l2(const std::vector<float>& gpu, const ref::Array& ref);
double rel_l2(const Tensor& gpu, const ref::Array& ref);

// Checks analytic gradients of L(x) = sum(dy * f(x)) against central differences in double
// precision at up to `samples` entries of x (all when x is small). Returns the worst relative
// error (|numeric - analytic| / max(1, |numeric|)); infinity when any entry of `analytic` (all
// of them, not only the sampled ones) is NaN or infinite, or its size differs from x's.
double gradient_error(const std::function<ref::Array(const ref::Array&)>& f, const ref::Array& x, const ref::Array& dy,
                      const ref::Array& analytic, int samples = 60);

}  // namespace kp::test
