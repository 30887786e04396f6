#include "particle_organ_model/core/common/parallel.hpp"

#include <chrono>
#include <exception>
#include <string>

#include "particle_organ_model/core/common/errors.hpp"

namespace particle_organ_model {
namespace core {

namespace {

/// Spins until done() or about kSpinMicroseconds have passed (then the caller blocks on its
/// condition variable as before). Waking a blocked thread costs a futex call and, on a virtual
/// machine, an interrupt: tens of microseconds, while the World's parallel phases (an xpbd
/// sub-step has about 28) follow each other within microseconds. Yields now and then, so that a
/// pool with more threads than cores does not starve the thread doing the work.
template <class Done>
void spinBriefly(Done&& done) {
  constexpr double kSpinMicroseconds = 50.0;
  const auto start = std::chrono::steady_clock::now();
  for (unsigned k = 1;; ++k) {
    if (done()) return;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
    if (k % 64 == 0) {
      if (std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
              .count() > kSpinMicroseconds)
        return;
      std::this_thread::yield();
    }
  }
}

}  // namespace

ThreadPool::ThreadPool(int threads) : threads_(threads) {
  if (threads < 1 || threads > 256) {
    throw InvalidArgument("threads must be in [1, 256], got " + std::to_string(threads));
  }
  for (int t = 1; t < threads_; ++t) workers_.emplace_back(&ThreadPool::worker, this, t);
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto& w : workers_) w.join();
}

void ThreadPool::worker(int t) {
  std::size_t seen = 0;
  for (;;) {
    const std::function<void(int)>* job;
    spinBriefly([&] {
      return stop_.load(std::memory_order_acquire) ||
             generation_.load(std::memory_order_acquire) != seen;
    });
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      job = job_;
    }
    std::exception_ptr err;
    try {
      (*job)(t);
    } catch (...) {
      err = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (err && !error_) error_ = err;
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::run(const std::function<void(int)>& fn) {
  if (threads_ == 1) {
    fn(0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = &fn;
    pending_ = threads_ - 1;
    error_ = nullptr;
    ++generation_;
  }
  start_cv_.notify_all();
  std::exception_ptr mine;
  try {
    fn(0);
  } catch (...) {
    mine = std::current_exception();
  }
  std::exception_ptr err;
  spinBriefly([&] { return pending_.load(std::memory_order_acquire) == 0; });
  {
    std::unique_lock<std::mutex> lock(mutex_);
    done_cv_.wait(lock, [&] { return pending_ == 0; });
    job_ = nullptr;
    err = mine ? mine : error_;
    error_ = nullptr;
  }
  if (err) std::rethrow_exception(err);
}

}  // namespace core
}  // namespace particle_organ_model
