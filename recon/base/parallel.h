// The library's one parallel loop: a fixed schedule over plain threads, so
// what each worker computes (and any per-worker partial sum) depends on the
// thread count only, never on timing: results repeat run to run.
#pragma once

#include <algorithm>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace envrecon {

// The threads a loop runs on: `requested`, or every core for 0 (at least 1).
inline int ThreadCount(int requested) {
  if (requested > 0) return requested;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Calls f(begin, end, worker) over [0, n) in chunks of `chunk` consecutive
// items: chunk k goes to worker k % workers, workers = min(threads, chunks)
// (worker 0 is the calling thread). The first exception a worker throws is
// rethrown once every worker has finished.
template <typename F>
void ParallelFor(size_t n, int threads, size_t chunk, F&& f) {
  chunk = std::max<size_t>(1, chunk);
  const size_t chunks = (n + chunk - 1) / chunk;
  if (chunks == 0) return;
  const int workers = static_cast<int>(std::min<size_t>(static_cast<size_t>(std::max(1, threads)), chunks));
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto run = [&](int worker) {
    try {
      for (size_t k = static_cast<size_t>(worker); k < chunks; k += static_cast<size_t>(workers))
        f(k * chunk, std::min(n, (k + 1) * chunk), worker);
    } catch (...) {
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(workers - 1));
  for (int w = 1; w < workers; ++w) pool.emplace_back(run, w);
  run(0);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace envrecon
