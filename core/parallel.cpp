#include "core/parallel.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace kp {

int worker_count(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void parallel_for(std::size_t count, int threads, const std::function<void(std::size_t)>& fn,
                  const ProgressFn& progress) {
  if (count == 0) {
    if (progress) progress(0, 0);
    return;
  }
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(worker_count(threads)), count);
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first;
  std::mutex m;
  std::condition_variable finished;
  std::size_t running = workers;
  auto work = [&] {
    for (std::size_t i; !failed && (i = next++) < count;) {
      try {
        fn(i);
        ++done;
      } catch (...) {
        std::lock_guard lock(m);
        if (!first) first = std::current_exception();
        failed = true;
      }
    }
    std::lock_guard lock(m);
    --running;
    finished.notify_all();
  };
  std::vector<std::thread> pool;
  pool.reserve(workers);
  for (std::size_t t = 0; t < workers; ++t) pool.emplace_back(work);
  {
    std::unique_lock lock(m);
    while (running > 0) {
      finished.wait_for(lock, std::chrono::milliseconds(100));
      if (progress && running > 0 && !failed) {
        lock.unlock();
        progress(done, count);
        lock.lock();
      }
    }
  }
  for (auto& t : pool) t.join();
  if (first) std::rethrow_exception(first);
  if (progress) progress(count, count);
}

}  // namespace kp
