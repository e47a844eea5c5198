// The worker pool: every item once, progress on the caller's thread, and a failure that stops the
// run at once and reaches the caller (a pool that waits for items nobody will run hangs the tool).
#include "core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "core/error.h"

namespace kp {
namespace {

TEST(ParallelFor, RunsEveryItemOnceAndReportsProgress) {
  for (int threads : {1, 3, 8}) {
    std::vector<std::atomic<int>> hits(1000);
    std::vector<std::size_t> seen;
    const auto caller = std::this_thread::get_id();
    bool on_caller = true;
    parallel_for(
        hits.size(), threads, [&](std::size_t i) { ++hits[i]; },
        [&](std::size_t done, std::size_t total) {
          on_caller = on_caller && std::this_thread::get_id() == caller;
          EXPECT_EQ(total, hits.size());
          seen.push_back(done);
        });
    for (const auto& h : hits) EXPECT_EQ(h.load(), 1) << threads << " threads";
    EXPECT_TRUE(on_caller);
    ASSERT_FALSE(seen.empty());
    EXPECT_EQ(seen.back(), hits.size());
    for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_LE(seen[i - 1], seen[i]);
  }
  bool called = false;
  parallel_for(0, 4, [&](std::size_t) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ParallelFor, TheFirstFailureStopsTheRunAndReachesTheCaller) {
  std::atomic<int> ran{0};
  const auto t0 = std::chrono::steady_clock::now();
  try {
    parallel_for(10000, 2, [&](std::size_t i) {
      ++ran;
      if (i == 5) throw Error("item 5 is broken");
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    FAIL() << "no exception";
  } catch (const Error& e) { EXPECT_STREQ(e.what(), "item 5 is broken"); }
  // 10000 items of 1 ms on 2 threads take 5 s; stopping at the failure takes milliseconds.
  EXPECT_LT(ran.load(), 100);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
}

TEST(ParallelFor, NonKeyposeExceptionsKeepTheirType) {
  EXPECT_THROW(parallel_for(10, 3,
                            [](std::size_t i) {
                              if (i == 9) throw std::out_of_range("nine");
                            }),
               std::out_of_range);
}

}  // namespace
}  // namespace kp
