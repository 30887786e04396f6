/// @file parallel.hpp
/// A small fixed-size pool of std::threads for data-parallel loops. Work is split into a fixed
/// number of chunks that depend only on the thread count, never on timing, so that results
/// reduced chunk by chunk in chunk order are bitwise reproducible for a given thread count.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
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
  /// The first exception thrown by any fn is rethrown here (after all finished).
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
  std::size_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace core
}  // namespace particle_organ_model
