// The project's one worker pool. parallel_for runs fn(i) for every i in [0, count) on `threads`
// threads (0: one per core). The first exception stops the hand-out of new items; the items that
// are running finish; then the caller gets that exception rethrown. progress(done, count) runs on
// the calling thread about every 100 ms and once at the end of a successful run.
#pragma once

#include <cstddef>
#include <functional>

namespace kp {

using ProgressFn = std::function<void(std::size_t done, std::size_t total)>;

void parallel_for(std::size_t count, int threads, const std::function<void(std::size_t)>& fn,
                  const ProgressFn& progress = {});

// threads if positive, else the machine's core count (at least 1).
int worker_count(int threads);

}  // namespace kp
