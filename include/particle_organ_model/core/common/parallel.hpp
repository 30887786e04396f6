/// @file parallel.hpp
/// A small fixed-size pool of std::threads for data-parallel loops. Work is split into a fixed
/// number of chunks that depend only on the thread count, never on timing, so that results
/// reduced chunk by chunk in chunk order are bitwise reproducible for a given thread count.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

namespace particle_organ_model {
namespace core {

class ThreadPool {
 public:
  /// @param threads total number of threads including the caller (>= 1; 1 = no worker threads).
  /// @throw InvalidArgument when threads < 1 or > 256.
  explicit ThreadPool(int threads = 1);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return threads_; }

  /// Runs fn(t) for t = 0 .. threads()-1, t = 0 on the calling thread, and waits for all.
  /// The first exception thrown by any fn is rethrown here (after all finished). Idle workers and
  /// the waiting caller spin for about 50 us before they block, so that back-to-back calls do
  /// not pay a wake-up each.
  void run(const std::function<void(int)>& fn);

  /// Range [begin, end) of chunk t when n items are split into `parts` contiguous chunks.
  static void chunk(std::size_t n, int parts, int t, std::size_t* begin, std::size_t* end) {
    *begin = n * static_cast<std::size_t>(t) / static_cast<std::size_t>(parts);
    *end = n * static_cast<std::size_t>(t + 1) / static_cast<std::size_t>(parts);
  }

 private:
  void worker(int t);
  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int)>* job_ = nullptr;
  // Written under mutex_; atomic so that the waits can spin on them before blocking.
  std::atomic<std::size_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stop_{false};
  std::exception_ptr error_;
};

/// The one parallel-for of the core: calls f(begin, end, t) on the fixed chunks
/// ThreadPool::chunk(count, threads, t) of [0, count), one per thread t, and waits; serially as
/// f(0, count, 0) without a pool, with one thread or when count < serial_below (small loops are
/// not worth waking the workers). The chunks depend on the thread count only.
template <class F>
void parallelChunks(ThreadPool* pool, std::size_t count, std::size_t serial_below, F&& f) {
  const int nt = pool ? pool->threads() : 1;
  if (nt == 1 || count < serial_below) {
    f(std::size_t(0), count, 0);
    return;
  }
  pool->run([&](int t) {
    std::size_t b, e;
    ThreadPool::chunk(count, nt, t, &b, &e);
    f(b, e, t);
  });
}

}  // namespace core
}  // namespace particle_organ_model
